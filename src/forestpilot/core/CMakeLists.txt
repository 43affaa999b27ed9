forestpilot_layer(core
  SOURCES
    rng.cpp
  PUBLIC_DEPS
    opencv_core
)
