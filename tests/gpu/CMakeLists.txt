add_library(nebel_gputest STATIC gpu_test.cpp)
target_link_libraries(nebel_gputest PUBLIC nebel_render GTest::gtest)

nebel_add_test(NAME test_pixel LABEL pixel
  SOURCES test_ground.cpp
  LIBS nebel_gputest nebel_optics)
include(${CMAKE_CURRENT_SOURCE_DIR}/sort_tests.cmake OPTIONAL)
