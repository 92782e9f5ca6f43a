# The nebel executable (thin: command line -> subcommands). Placed at build/nebel.
# The subcommands are a library so that `nebel view` (src/viewer) can share their file helpers
# (lowerExtension, writeTextAtomic) with an explicit link instead of reaching into the executable.
add_library(nebel_commands STATIC commands.cpp outputs.cpp video.cpp volume_tools.cpp)
target_link_libraries(nebel_commands PUBLIC nebel_render)
add_executable(nebel main.cpp)
target_link_libraries(nebel PRIVATE nebel_commands nebel_viewer CLI11::CLI11)
set_target_properties(nebel PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
