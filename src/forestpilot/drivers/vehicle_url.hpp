// Where a drone is: the --vehicle address of fly, dagger and evaluate.
//
//     sim                                         the embedded simulator (the default)
//     ardrone2://192.168.1.1                      AR.Drone 2.0: AT 5556, navdata 5554, video 5555
//     tello://192.168.10.1                        Tello: commands 8889, state 8890, video 11111
//     tello://127.0.0.1:9000?state=9001&video=9002&truth=9003
//     mavlink://127.0.0.1                         PX4 or ArduPilot: MAVLink 14580/14540, RTP 5600
//     mavlink+serial:///dev/ttyACM0?baud=921600   the same over the flight controller's USB port
//
// The scheme names a registered drone kind (drone_kind.hpp), which gives the host's and the ports'
// defaults; the parser knows no kind by name. Every kind names its ports the same way: the port
// after the host is the command port (AT commands, Tello SDK commands); `state` is the telemetry
// port (navdata, Tello state), `video` the video port (PaVE over TCP, raw H.264 over UDP). `truth`
// (emulators only) is the port on which `forestpilot emulate` sends its simulator's ground truth,
// so evaluate can measure a flight. `hfov` (degrees) and `rate` (Hz) state the camera's field of
// view and frame rate when they are not the drone's documented ones (an emulator rendering the
// simulator's camera says so in the address it prints). A kind with a serial link
// (DroneKind::serial_line) is also SCHEME+serial:///DEVICE, with `baud` (default 921600) in the
// query instead of the host, the command port and `state`.
#pragma once

#include <string>

namespace forestpilot::drivers {

struct DroneKind;

inline constexpr int kDefaultBaud = 921600;  // PX4's and ArduPilot's USB and TELEM2 rate

struct VehicleUrl {
  std::string scheme;  // the drone kind's (drone_kind.hpp): "ardrone2", "tello"
  std::string host;
  int command_port = 0;
  int state_port = 0;
  int video_port = 0;
  int truth_port = 0;     // 0: no ground truth (a real drone)
  double hfov_deg = 0.0;  // 0: the drone's documented field of view
  double rate_hz = 0.0;   // 0: the drone's documented frame rate
  // --camera: the companion computer's camera, for a kind with DroneKind::separate_camera
  // (camera_source.hpp); empty: the drone's own video stream. Not part of the address.
  std::string camera;
  std::string serial_device;  // SCHEME+serial://: the line ("/dev/ttyACM0"); empty: UDP
  int baud = 0;               // of the serial line
  bool is_serial() const { return !serial_device.empty(); }
  std::string str() const;
};

// True for an address of a drone ("SCHEME://..."), false for "sim".
bool is_drone_url(const std::string& text);

// Parses a drone address; throws forestpilot::Error naming the address and what is wrong (a
// scheme no kind registered, naming the registered ones; a port outside 1-65535, an unknown query
// key) with an example of a valid one.
VehicleUrl parse_vehicle_url(const std::string& text);

// The address of `kind` at its documented host and ports.
VehicleUrl default_ports(const DroneKind& kind);

}  // namespace forestpilot::drivers
