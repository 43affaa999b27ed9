# Command-line tests: they run the built forestpilot binary.
forestpilot_test(apps_tests
  SOURCES
    features_command_test.cpp
    train_command_test.cpp
    sim_command_test.cpp
    dagger_command_test.cpp
    eval_command_test.cpp
    drone_command_test.cpp
    emulate_command_test.cpp
    studio_command_test.cpp
  DEPS
    forestpilot::dagger
    forestpilot::drivers
    opencv_imgcodecs
    opencv_imgproc
    nlohmann_json::nlohmann_json
    SQLite::SQLite3
  LABELS apps
  TIMEOUT 120
  REALTIME "EmulateCommand.*:StudioCommand.*"
  REALTIME_TIMEOUT 90
)
target_compile_definitions(apps_tests PRIVATE FORESTPILOT_BINARY="$<TARGET_FILE:forestpilot>")
add_dependencies(apps_tests forestpilot)
