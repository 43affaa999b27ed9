forestpilot_test(control_tests
  SOURCES
    flight_features_test.cpp
    visual_memory_test.cpp
    controller_test.cpp
  DEPS
    forestpilot::control
    opencv_imgproc
  LABELS control
)
