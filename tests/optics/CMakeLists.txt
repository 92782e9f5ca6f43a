# tests for src/optics: segment oracle, pre-integration table, CPU reference renderer (CPU only).
nebel_add_test(NAME test_optics LABEL unit SOURCES test_segment.cpp test_preint.cpp test_reference.cpp LIBS nebel_optics)
nebel_add_test(NAME test_reference_media LABEL unit SOURCES test_reference_media.cpp LIBS nebel_optics nebel_terrain)
nebel_add_test(NAME test_optics_extremes LABEL unit SOURCES test_extremes.cpp LIBS nebel_optics)
nebel_add_test(NAME test_lighting LABEL unit SOURCES test_lighting.cpp test_volume_shadow.cpp test_phase.cpp test_walks.cpp LIBS nebel_optics nebel_volume)
