# `nebel view`: window, swapchain, present pass, panel, loader and input on the same Renderer as
# `nebel render`. camera_control, script and view_settings need neither Vulkan nor GLFW (tests/viewer).
# It needs GLFW (libglfw3-dev); its panel uses Dear ImGui's GLFW and Vulkan backends from Debian's
# libimgui-dev 1.86 (pkg-config imgui) where installed; without it the overlay goes to the window title.
find_package(glfw3 3.3 REQUIRED)
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(NEBEL_IMGUI IMPORTED_TARGET imgui)
endif()
add_library(nebel_viewer STATIC
  camera_control.cpp
  script.cpp
  view_settings.cpp
  scene_loader.cpp
  window.cpp
  overlay.cpp
  present_pass.cpp
  viewer.cpp
  viewer_input.cpp
  viewer_report.cpp
)
target_link_libraries(nebel_viewer PUBLIC nebel_render glfw PRIVATE nebel_commands)
find_file(NEBEL_IMGUI_VULKAN_BACKEND backends/imgui_impl_vulkan.h HINTS ${NEBEL_IMGUI_INCLUDE_DIRS})
if(NEBEL_IMGUI_FOUND AND NEBEL_IMGUI_VULKAN_BACKEND)
  target_link_libraries(nebel_viewer PRIVATE PkgConfig::NEBEL_IMGUI)
  set_source_files_properties(overlay.cpp PROPERTIES COMPILE_DEFINITIONS NEBEL_HAVE_IMGUI=1)
else()
  message(STATUS "nebel view: Dear ImGui (libimgui-dev) not found; the overlay goes to the window title")
endif()
