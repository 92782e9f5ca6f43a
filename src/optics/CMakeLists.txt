# Optics: segment integrals, the pre-integration table maths and the CPU reference renderer (no Vulkan).
add_library(nebel_optics STATIC
  shading.cpp
  segment.cpp
  preint.cpp
  reference.cpp
  bvh.cpp
  lighting.cpp
  volume_shadow.cpp
  walks.cpp
)
target_link_libraries(nebel_optics PUBLIC nebel_core nebel_volume nebel_terrain PRIVATE TBB::tbb)
