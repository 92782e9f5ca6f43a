# Volumes: OpenVDB loading and the lattice tetrahedral mesh (no Vulkan).
add_library(nebel_volume STATIC
  lattice_mesh.cpp
  lattice_build.cpp
  vdb_volume.cpp
  procedural_volume.cpp
  pvm.cpp
  cloudgen.cpp
  vdb_write.cpp
  tet_hierarchy.cpp
)
# blosc and zlib: vdb_volume.cpp decompresses every chunk of a grid before OpenVDB reads it.
target_link_libraries(nebel_volume PUBLIC nebel_core PRIVATE OpenVDB::openvdb TBB::tbb blosc z)
