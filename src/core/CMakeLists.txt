# Device-free basics: errors, scene description, camera, images, transfer functions.
add_library(nebel_core STATIC
  error.cpp
  json_reader.cpp
  scene.cpp
  camera.cpp
  animation.cpp
  image_io.cpp
  image_compare.cpp
  temp_files.cpp
  tonemap.cpp
  progress.cpp
)
target_include_directories(nebel_core PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR})
target_link_libraries(nebel_core PUBLIC glm::glm fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE OpenEXR::OpenEXR Imath::Imath PNG::PNG)
