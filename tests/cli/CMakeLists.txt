nebel_add_test(NAME test_cli LABEL pixel SOURCES test_cli.cpp LIBS nebel_core)
add_dependencies(test_cli nebel)
