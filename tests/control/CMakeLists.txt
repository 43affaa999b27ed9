forestpilot_test(control_tests
  SOURCES
    flight_features_test.cpp
  DEPS
    forestpilot::control
  LABELS control
)
