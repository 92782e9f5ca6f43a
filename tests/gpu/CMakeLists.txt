add_library(nebel_gputest STATIC gpu_test.cpp volume_scenes.cpp)
target_link_libraries(nebel_gputest PUBLIC nebel_render nebel_volume GTest::gtest)

nebel_add_test(NAME test_pixel LABEL pixel
  SOURCES test_ground.cpp test_volume_pixels.cpp test_fog.cpp test_terrain_shadow.cpp test_volume_shadow.cpp test_phase.cpp
  LIBS nebel_gputest nebel_optics)
# vk::Buffer/vk::Image device-limit checks and the pass timer at hostile sizes (step 9).
nebel_add_test(NAME test_resources LABEL gpu SOURCES test_resources.cpp LIBS nebel_gputest)
include(${CMAKE_CURRENT_SOURCE_DIR}/sort_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/volume_tests.cmake OPTIONAL)
nebel_add_test(NAME test_context LABEL gpu SOURCES test_context.cpp LIBS nebel_vk)
