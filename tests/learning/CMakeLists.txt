forestpilot_test(learning_tests
  SOURCES
    statistics_test.cpp
    ridge_test.cpp
    linear_model_test.cpp
    trainer_test.cpp
    flight_tree_test.cpp
  DEPS
    forestpilot::learning
    nlohmann_json::nlohmann_json
  LABELS learning
)
