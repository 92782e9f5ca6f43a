# Tests that run build/nebel as a user would (so they depend on it). SLOW_DEFINE: also a twin of the
# same sources labelled slow, built with that definition (its long cases only).
function(nebel_add_cli_test name label)
  cmake_parse_arguments(ARG "" "SLOW_DEFINE" "" ${ARGN})
  nebel_add_test(NAME ${name} LABEL ${label} SOURCES ${name}.cpp LIBS nebel_core)
  add_dependencies(${name} nebel)
  if(ARG_SLOW_DEFINE)
    nebel_add_test(NAME ${name}_slow LABEL slow SOURCES ${name}.cpp LIBS nebel_core)
    add_dependencies(${name}_slow nebel)
    target_compile_definitions(${name}_slow PRIVATE ${ARG_SLOW_DEFINE}=1)
  endif()
endfunction()

nebel_add_cli_test(test_cli pixel)
# nebel view in a window: a private Xvfb (xvfb-run), else $DISPLAY; skipped without either.
nebel_add_cli_test(test_viewer gpu)
# What --stats reports a scene made: passes, tables and device memory (a scene models only what it names).
nebel_add_cli_test(test_stats pixel)
# Device limits and faults through the CLI (lowered limits, injected device loss); the 512^3 cloud is slow.
nebel_add_cli_test(test_limits pixel SLOW_DEFINE NEBEL_LIMITS_SLOW)
# Step 9: outputs never overwrite inputs or each other, series checked whole, nothing half-written
# after an error or a signal; the step-9 rows of the bad-input checklist.
nebel_add_cli_test(test_outputs pixel)
# Step 9 hostile input through the CLI (device limits, many volumes, thin maps, grid budget, scene files,
# patterns, the float range), each bounded in time and peak memory; the per-frame memory soak is slow.
nebel_add_cli_test(test_hostile pixel SLOW_DEFINE NEBEL_HOSTILE_SLOW)
# Step 13: animations (frame patterns, camera paths, series by time), frame ranges byte-identical to the
# whole, video through ffmpeg (a stand-in everywhere, the real one where installed), GeoTIFF terrain.
nebel_add_cli_test(test_workflows pixel)
target_link_libraries(test_workflows PRIVATE GDAL::GDAL)
