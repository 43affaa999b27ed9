forestpilot_test(dagger_tests
  SOURCES
    rollout_test.cpp
    dagger_test.cpp
  DEPS
    forestpilot::dagger
    forestpilot::eval
    SQLite::SQLite3
  LABELS dagger
)
