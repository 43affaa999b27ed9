forestpilot_test(core_tests
  SOURCES
    rng_test.cpp
    validity_test.cpp
  DEPS
    forestpilot::core
  LABELS core
)
