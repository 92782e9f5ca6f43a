# The renderer: scene -> GPU resources -> passes -> image. The only module that knows both the scene and Vulkan.
add_library(nebel_render STATIC
  renderer.cpp
  volume_renderer.cpp
  tet_source.cpp
  brick_source.cpp
  volume_raster.cpp
  preint_table.cpp
  radiance_pass.cpp
  walk_pass.cpp
  terrain_renderer.cpp
  radix_sort.cpp
)
target_link_libraries(nebel_render PUBLIC nebel_vk nebel_core nebel_volume nebel_optics nebel_terrain PRIVATE nebel_shaders TBB::tbb)
