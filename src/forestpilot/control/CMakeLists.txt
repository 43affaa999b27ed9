forestpilot_layer(control
  SOURCES
    flight_features.cpp
    controller.cpp
  PUBLIC_DEPS
    forestpilot::vision
)
