// The Parrot AR.Drone 2.0 over its SDK protocol (ardrone2_protocol.hpp):
//   AT commands  UDP to HOST:5556, at most 1024 bytes per datagram, increasing sequence numbers,
//                resent every 30 ms (well within the drone's 2 s communication watchdog)
//   navdata      UDP from HOST:5554: this driver sends the wake-up datagram, switches the drone to
//                navdata demo mode with AT*CONFIG and waits for the acknowledgement bit, then
//                clears it with AT*CTRL=5; every packet's checksum is verified
//   video        TCP to HOST:5555, PaVE frames carrying H.264 (640x360)
// Motion: AT*PCMD with progressive flag, roll = -lateral_tilt x lateral (a negative roll tilts
// left, forestpilot's lateral is + left), pitch = -forward_tilt x forward (a negative pitch flies
// forward), no vertical speed, no yaw rate: the drone's own control holds altitude and heading.
// A hover is AT*PCMD with flag 0.
#pragma once

#include <memory>

#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/drone_link.hpp"
#include "forestpilot/drivers/vehicle_url.hpp"

namespace forestpilot::drivers {

struct ArDrone2Options {
  // Gain: a full lateral command (+-1) tilts this fraction of the drone's maximum tilt.
  double lateral_tilt = 0.3;
  // Forward tilt while flying (fraction of the maximum tilt, scaled by Motion::forward).
  double forward_tilt = 0.1;
  double command_period_s = 0.03;
};

inline constexpr double kArDrone2HfovDeg = 92.0;  // documented field of view of the front camera
// The front camera's stream: 640x360 H.264 at 30 Hz.
inline constexpr CameraSpec kArDrone2Camera{640, 360, 30.0, kArDrone2HfovDeg};

std::unique_ptr<DroneLink> make_ardrone2_link(const VehicleUrl& url,
                                              const ArDrone2Options& options = {});

// The AR.Drone 2.0 in the drone registry (drone_kind.hpp): scheme `ardrone2`, 192.168.1.1, ports
// 5556, 5554 and 5555, the gain `lateral-tilt` (ArDrone2Options::lateral_tilt).
DroneKind ardrone2_drone_kind();

}  // namespace forestpilot::drivers
