# Terrain: height maps and the view-dependent quadtree LOD (Röttger et al. 1998) (no Vulkan).
add_library(nebel_terrain STATIC
  fog_tets.cpp
  heightmap.cpp
  terrain_lod.cpp
)
target_link_libraries(nebel_terrain PUBLIC nebel_core PRIVATE TBB::tbb)
