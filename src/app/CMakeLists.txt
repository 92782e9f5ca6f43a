# The nebel executable (thin: command line -> subcommands). Placed at build/nebel.
add_executable(nebel main.cpp commands.cpp volume_tools.cpp)
target_link_libraries(nebel PRIVATE nebel_render CLI11::CLI11)
set_target_properties(nebel PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
