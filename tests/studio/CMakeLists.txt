find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB_TESTS REQUIRED IMPORTED_TARGET cpp-httplib)

forestpilot_test(studio_tests
  SOURCES
    relabel_test.cpp
    server_test.cpp
    teaching_test.cpp
  DEPS
    forestpilot::studio
    forestpilot::dagger
    forestpilot::data
    PkgConfig::HTTPLIB_TESTS
    nlohmann_json::nlohmann_json
    opencv_imgcodecs
    SQLite::SQLite3
  LABELS studio
)
