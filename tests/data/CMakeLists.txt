forestpilot_test(data_tests
  SOURCES
    recording_test.cpp
    datasets_test.cpp
  DEPS
    forestpilot::data
    SQLite::SQLite3
    opencv_imgcodecs
  LABELS data
)
