nebel_add_test(NAME test_core LABEL unit
  SOURCES test_image_io.cpp test_image_compare.cpp test_scene.cpp test_camera.cpp test_enum_names.cpp test_animation.cpp
  LIBS nebel_core nebel_optics OpenEXR::OpenEXR Imath::Imath)
