forestpilot_layer(data SOURCES recording.cpp datasets.cpp PUBLIC_DEPS
                      forestpilot::learning forestpilot::vision opencv_core PRIVATE_DEPS
                          SQLite::SQLite3 opencv_imgcodecs nlohmann_json::nlohmann_json)
