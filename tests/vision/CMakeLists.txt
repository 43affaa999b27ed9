forestpilot_test(vision_tests
  SOURCES
    layout_test.cpp
    windows_test.cpp
  DEPS
    forestpilot::vision
    nlohmann_json::nlohmann_json
  LABELS vision
)
