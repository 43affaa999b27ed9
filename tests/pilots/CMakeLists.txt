forestpilot_test(pilots_tests
  SOURCES
    baselines_test.cpp
    policy_pilot_test.cpp
  DEPS
    forestpilot::pilots
  LABELS pilots
)
