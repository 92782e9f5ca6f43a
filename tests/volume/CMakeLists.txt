# tests for src/volume
nebel_add_test(NAME test_volume LABEL unit
  SOURCES test_vdb_volume.cpp test_lattice_mesh.cpp
  LIBS nebel_volume OpenVDB::openvdb TBB::tbb)
nebel_add_test(NAME test_volume_tools LABEL unit
  SOURCES test_pvm.cpp test_cloudgen.cpp
  LIBS nebel_volume OpenVDB::openvdb TBB::tbb)
nebel_add_test(NAME test_tet_hierarchy LABEL unit
  SOURCES test_tet_hierarchy.cpp
  LIBS nebel_volume TBB::tbb)
