# tests for src/terrain
nebel_add_test(NAME test_terrain LABEL unit
  SOURCES test_fog_prisms.cpp test_fog_tets.cpp test_heightmap.cpp test_terrain_data.cpp test_terrain_lod.cpp
  test_geotiff.cpp test_sun_horizon.cpp
  LIBS nebel_terrain GDAL::GDAL)
