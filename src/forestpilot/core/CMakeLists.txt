forestpilot_layer(core
  SOURCES
    camera.cpp
    rng.cpp
  PUBLIC_DEPS
    opencv_core
    nlohmann_json::nlohmann_json
)
