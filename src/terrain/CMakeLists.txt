# Terrain: height maps, the view-dependent quadtree LOD (Röttger et al. 1998), the loaded terrain and
# the fog layers' prism geometry (no Vulkan).
add_library(nebel_terrain STATIC
  fog_prisms.cpp
  fog_tets.cpp
  geotiff.cpp
  heightmap.cpp
  sun_horizon.cpp
  terrain_data.cpp
  terrain_lod.cpp
)
target_link_libraries(nebel_terrain PUBLIC nebel_core PRIVATE TBB::tbb GDAL::GDAL)
