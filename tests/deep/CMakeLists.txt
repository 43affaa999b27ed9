forestpilot_test(deep_tests
  SOURCES
    cnn_test.cpp
  DEPS
    forestpilot::deep
    opencv_imgproc
  LABELS deep
)
