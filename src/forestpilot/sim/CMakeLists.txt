# sim implements the header-only Vehicle interface of control/vehicle.hpp; it links core only.
forestpilot_layer(sim
  SOURCES
    obstacle.cpp
    dynamics.cpp
    world.cpp
    renderer.cpp
    sim_vehicle.cpp
    map.cpp
  PUBLIC_DEPS
    forestpilot::core
    opencv_imgproc
  PRIVATE_DEPS
    yaml-cpp
    opencv_imgcodecs
)
