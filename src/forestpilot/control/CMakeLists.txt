forestpilot_layer(control
  SOURCES
    flight_features.cpp
  PUBLIC_DEPS
    forestpilot::vision
)
