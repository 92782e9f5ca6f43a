# tests for src/viewer: the parts that need no device and no window (camera control, input script, settings).
nebel_add_test(NAME test_viewer_unit LABEL unit
  SOURCES test_camera_control.cpp test_script.cpp test_view_settings.cpp
  LIBS nebel_viewer)
