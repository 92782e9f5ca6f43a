nebel_add_test(NAME test_cli LABEL pixel SOURCES test_cli.cpp LIBS nebel_core)
add_dependencies(test_cli nebel)
# nebel view in a window: a private Xvfb (xvfb-run), else $DISPLAY; skipped without either.
nebel_add_test(NAME test_viewer LABEL gpu SOURCES test_viewer.cpp LIBS nebel_core)
add_dependencies(test_viewer nebel)
