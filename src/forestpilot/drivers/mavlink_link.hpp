// A MAVLink 2 autopilot, PX4 or ArduPilot, with the camera of its companion computer
// (mavlink_protocol.hpp, mavlink_transport.hpp, camera_source.hpp):
//   MAVLink  UDP: this computer receives on the state port (14540, PX4's port for offboard APIs)
//            and sends to HOST:command port (14580) until the autopilot's first HEARTBEAT, then to
//            the address that heartbeat came from, as a ground station answers (ArduPilot and
//            mavlink-router send from a port of their choosing). forestpilot is an onboard
//            computer (MAV_TYPE_ONBOARD_CONTROLLER, component 191) and sends its HEARTBEAT at 1 Hz.
//            Or, for SCHEME+serial:///dev/ttyACM0?baud=N, the flight controller's serial line
//            (mavlink_transport.hpp, serial_port.hpp): the same messages, as a byte stream.
//   video    UDP port 5600 on this computer: H.264 over RTP (RFC 6184), as
//            `gst-launch-1.0 v4l2src ! videoconvert ! x264enc tune=zerolatency ! rtph264pay !
//            udpsink host=127.0.0.1 port=5600` sends it from the companion's camera; or the
//            camera of --camera (VehicleUrl::camera): a V4L2 device, an RTSP stream, a video
//            file (camera_source.hpp).
//
// connect() asks the autopilot for ATTITUDE, LOCAL_POSITION_NED, EXTENDED_SYS_STATE and SYS_STATUS
// at 20 Hz (MAV_CMD_SET_MESSAGE_INTERVAL); the link check needs an autopilot's HEARTBEAT of the
// kind of the address (px4:// refuses an ArduPilot, naming the right scheme), an accepted
// COMMAND_ACK, both the attitude and the local position, and a decoded frame.
//
// takeoff() starts a sequence the link's receive thread runs, each command resent every 0.5 s
// until the autopilot shows it done:
//   PX4        arm; MAV_CMD_NAV_TAKEOFF (to its MIS_TAKEOFF_ALT); once in the air, zero-velocity
//              setpoints for 0.5 s (PX4 engages offboard only under a stream of them), then
//              MAV_CMD_DO_SET_MODE offboard; flying once the heartbeat says offboard.
//   ArduPilot  MAV_CMD_DO_SET_MODE guided; arm; MAV_CMD_NAV_TAKEOFF to the `altitude` gain;
//              flying once within 10% of it.
// move() is a SET_POSITION_TARGET_LOCAL_NED velocity in body axes (MAV_FRAME_BODY_NED): forward
// speed x Motion::forward, and to the left lateral speed x Motion::lateral; z velocity and yaw
// rate 0, so the autopilot holds its altitude and heading. land() is MAV_CMD_NAV_LAND; emergency()
// a forced disarm (MAV_CMD_COMPONENT_ARM_DISARM, param2 21196): the motors stop in the air.
// If the autopilot leaves offboard or guided while flying (the person's RC took over, or its own
// failsafe), the link says so once and never asks for the mode again.
//
// Telemetry in REP 103: yaw counter-clockwise is minus ATTITUDE's clockwise yaw; the lateral
// velocity is LOCAL_POSITION_NED's north and east velocity turned into body axes by that yaw, +
// left; the altitude is -z; the battery SYS_STATUS's battery_remaining; emergency a heartbeat in
// MAV_STATE_EMERGENCY or FLIGHT_TERMINATION.
#pragma once

#include <memory>

#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/drone_link.hpp"
#include "forestpilot/drivers/vehicle_url.hpp"

namespace forestpilot::drivers {

// The autopilot an address flies: px4:// and ardupilot:// insist on theirs, mavlink:// flies the
// one whose heartbeat comes first.
enum class Autopilot { px4, ardupilot, either };

struct MavlinkOptions {
  Autopilot autopilot = Autopilot::px4;
  double lateral_speed_mps = 1.0;  // a full lateral command (+-1) asks this speed, m/s
  double forward_speed_mps = 1.0;  // Motion::forward = 1 asks this speed, m/s
  double altitude_m = 1.5;         // ArduPilot's takeoff altitude (PX4 takes MIS_TAKEOFF_ALT)
  double command_period_s = 0.05;  // setpoints at 20 Hz (PX4 leaves offboard below 2 Hz)
};

// The companion computer's camera as the stream arrives: 640x480 at 30 Hz; its field of view is
// the camera's and is given with the address's `hfov` (this default is a common 90 degrees).
inline constexpr CameraSpec kCompanionCamera{640, 480, 30.0, 90.0};
inline constexpr int kMavlinkCommandPort = 14580, kMavlinkStatePort = 14540, kRtpVideoPort = 5600;

std::unique_ptr<DroneLink> make_mavlink_link(const VehicleUrl& url, const MavlinkOptions& options);

// The autopilots in the drone registry (drone_kind.hpp): schemes `mavlink` (either), `px4` and
// `ardupilot`, host 127.0.0.1 (the autopilot through mavlink-router on the companion, or a SITL),
// ports 14580, 14540 and 5600, the gains `lateral-speed` and `forward-speed` (m/s) and, but for
// px4, `altitude` (ArduPilot's takeoff altitude, m).
DroneKind mavlink_drone_kind();
DroneKind px4_drone_kind();
DroneKind ardupilot_drone_kind();

}  // namespace forestpilot::drivers
