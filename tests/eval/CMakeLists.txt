forestpilot_test(eval_tests
  SOURCES
    metrics_test.cpp
    evaluate_test.cpp
    report_test.cpp
  DEPS
    forestpilot::eval
  LABELS eval
)
