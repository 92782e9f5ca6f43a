nebel_add_test(NAME test_core LABEL unit
  SOURCES test_image_io.cpp test_scene.cpp test_camera.cpp
  LIBS nebel_core nebel_optics OpenEXR::OpenEXR Imath::Imath)
