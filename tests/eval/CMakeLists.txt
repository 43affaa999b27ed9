forestpilot_test(eval_tests
  SOURCES
    metrics_test.cpp
    evaluate_test.cpp
    report_test.cpp
    reproduce_test.cpp
    beyond_test.cpp
  DEPS
    forestpilot::eval
    SQLite::SQLite3
    nlohmann_json::nlohmann_json
  LABELS eval
)
