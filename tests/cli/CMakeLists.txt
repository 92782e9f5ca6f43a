nebel_add_test(NAME test_cli LABEL pixel SOURCES test_cli.cpp LIBS nebel_core)
add_dependencies(test_cli nebel)
# nebel view in a window: a private Xvfb (xvfb-run), else $DISPLAY; skipped without either.
nebel_add_test(NAME test_viewer LABEL gpu SOURCES test_viewer.cpp LIBS nebel_core)
add_dependencies(test_viewer nebel)
# What --stats reports a scene made: passes, tables and device memory (a scene models only what it names).
nebel_add_test(NAME test_stats LABEL pixel SOURCES test_stats.cpp LIBS nebel_core)
add_dependencies(test_stats nebel)
# Device limits and faults through the CLI (lowered limits, injected device loss); the 512^3 cloud is slow.
nebel_add_test(NAME test_limits LABEL pixel SOURCES test_limits.cpp LIBS nebel_core)
add_dependencies(test_limits nebel)
nebel_add_test(NAME test_limits_slow LABEL slow SOURCES test_limits.cpp LIBS nebel_core)
add_dependencies(test_limits_slow nebel)
target_compile_definitions(test_limits_slow PRIVATE NEBEL_LIMITS_SLOW=1)
# Step 9: outputs never overwrite inputs or each other, series checked whole, nothing half-written
# after an error or a signal; the step-9 rows of the bad-input checklist.
nebel_add_test(NAME test_outputs LABEL pixel SOURCES test_outputs.cpp LIBS nebel_core)
add_dependencies(test_outputs nebel)
# Step 9 hostile input through the CLI (device limits, many volumes, thin maps, grid budget, scene files,
# patterns), each bounded in time and peak memory; the per-frame memory soak is slow.
nebel_add_test(NAME test_hostile LABEL pixel SOURCES test_hostile.cpp LIBS nebel_core)
add_dependencies(test_hostile nebel)
nebel_add_test(NAME test_hostile_slow LABEL slow SOURCES test_hostile.cpp LIBS nebel_core)
add_dependencies(test_hostile_slow nebel)
target_compile_definitions(test_hostile_slow PRIVATE NEBEL_HOSTILE_SLOW=1)
