// The DJI/Ryze Tello over its SDK 2.0 text protocol (tello_protocol.hpp):
//   commands  UDP to HOST:8889 ("command", "streamon", "takeoff", "land", "emergency", "rc a b c
//   d");
//             replies ("ok", "error ...") come back to the sending port; `rc` gets none
//   state     UDP to this computer's port 8890, one state string per datagram (about 10 Hz)
//   video     UDP to this computer's port 11111, H.264 (960x720) cut into datagrams
// Motion: `rc a b 0 0` at the command rate, a = -lateral_percent x lateral (the Tello's a is +
// right, forestpilot's lateral + left), b = forward_percent x forward.
#pragma once

#include <memory>

#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/drone_link.hpp"
#include "forestpilot/drivers/vehicle_url.hpp"

namespace forestpilot::drivers {

struct TelloOptions {
  // Gain: a full lateral command (+-1) is this percentage of the Tello's left-right input.
  double lateral_percent = 50.0;
  // Forward input while flying (percent of the Tello's forward input, scaled by Motion::forward).
  double forward_percent = 30.0;
  double command_period_s = 0.1;  // rc resends: the control rate
};

inline constexpr double kTelloHfovDeg = 82.6;  // documented field of view of the camera
// The stream: 960x720 H.264 at 30 Hz.
inline constexpr CameraSpec kTelloCamera{960, 720, 30.0, kTelloHfovDeg};

std::unique_ptr<DroneLink> make_tello_link(const VehicleUrl& url, const TelloOptions& options = {});

// The Tello in the drone registry (drone_kind.hpp): scheme `tello`, 192.168.10.1, ports 8889,
// 8890 and 11111, the gain `lateral-percent` (TelloOptions::lateral_percent).
DroneKind tello_drone_kind();

}  // namespace forestpilot::drivers
