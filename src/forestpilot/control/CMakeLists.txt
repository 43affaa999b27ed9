forestpilot_layer(control
  SOURCES
    flight_features.cpp
    controller.cpp
    paced_vehicle.cpp
  PUBLIC_DEPS
    forestpilot::vision
)
