# The nebel executable (thin: command line -> subcommands). Placed at build/nebel.
# `nebel view` needs GLFW (libglfw3-dev); its panel uses Dear ImGui's GLFW and Vulkan backends from
# Debian's libimgui-dev 1.86 (pkg-config imgui) where installed; without it the overlay goes to the
# window title.
find_package(glfw3 3.3 REQUIRED)
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(NEBEL_IMGUI IMPORTED_TARGET imgui)
endif()
add_executable(nebel main.cpp commands.cpp outputs.cpp volume_tools.cpp viewer.cpp)
target_link_libraries(nebel PRIVATE nebel_render CLI11::CLI11 glfw)
find_file(NEBEL_IMGUI_VULKAN_BACKEND backends/imgui_impl_vulkan.h HINTS ${NEBEL_IMGUI_INCLUDE_DIRS})
if(NEBEL_IMGUI_FOUND AND NEBEL_IMGUI_VULKAN_BACKEND)
  target_link_libraries(nebel PRIVATE PkgConfig::NEBEL_IMGUI)
  target_compile_definitions(nebel PRIVATE NEBEL_HAVE_IMGUI=1)
else()
  message(STATUS "nebel view: Dear ImGui (libimgui-dev) not found; the overlay goes to the window title")
endif()
set_target_properties(nebel PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
