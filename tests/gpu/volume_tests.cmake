# GPU tests of the volume pipeline's building blocks (pre-integration table, visibility order,
# determinism); included by tests/gpu/CMakeLists.txt.
nebel_add_test(NAME test_gpu_volume LABEL gpu SOURCES test_gpu_volume.cpp LIBS nebel_gputest nebel_optics)
nebel_add_test(NAME test_cloud LABEL pixel SOURCES test_cloud.cpp LIBS nebel_gputest nebel_optics)
nebel_add_test(NAME test_determinism LABEL pixel SOURCES test_determinism.cpp LIBS nebel_gputest)
nebel_add_test(NAME test_lod LABEL pixel SOURCES test_lod.cpp LIBS nebel_gputest nebel_optics)
nebel_add_test(NAME test_quality LABEL pixel SOURCES test_quality.cpp LIBS nebel_gputest nebel_optics)
nebel_add_test(NAME test_extremes LABEL pixel SOURCES test_extremes.cpp LIBS nebel_gputest nebel_optics)
