# Drivers for real drones: protocols (pure byte codecs), sockets, H.264, and the drone vehicles.
# Depends on the control interfaces only (control/vehicle.hpp, control/ground_truth.hpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavcodec libavutil libswscale)

forestpilot_layer(drivers
  SOURCES
    h264.cpp
    rtp_h264.cpp
    mavlink_link.cpp
    camera_source.cpp
    url_query.cpp
    serial_port.cpp
    mavlink_transport.cpp
    net.cpp
    vehicle_url.cpp
    drone_kind.cpp
    ardrone2_protocol.cpp
    tello_protocol.cpp
    mavlink_protocol.cpp
    mavlink_log.cpp
    failsafe.cpp
    person_keys.cpp
    truth.cpp
    drone_vehicle.cpp
    tello_link.cpp
    ardrone2_link.cpp
    capture.cpp
  PUBLIC_DEPS
    forestpilot::control
  PRIVATE_DEPS
    PkgConfig::LIBAV
    nlohmann_json::nlohmann_json
    spdlog::spdlog
    opencv_imgproc
    opencv_videoio
)
