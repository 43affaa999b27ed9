// Small value types shared by every layer.
//
// Frames and signs follow ROS REP 103: x forward, y left, z up, angles counter-clockwise positive.
// The lateral command is a number in [-1, 1], positive = left, 1 = the vehicle's full lateral
// speed.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>

namespace forestpilot {

// A command is "strong" when its magnitude exceeds this (the paper's active-avoidance threshold).
inline constexpr double kStrongCommand = 0.25;

// Clamps a lateral command to [-1, 1]; NaN becomes 0 (hover laterally) rather than propagating.
inline double clamp_command(double u) {
  if (!(u == u)) return 0.0;
  return u < -1.0 ? -1.0 : (u > 1.0 ? 1.0 : u);
}

// Navdata-like IMU reading, as the vehicle reports it (noisy on real and simulated drones).
struct ImuReading {
  double lateral_velocity_mps = 0.0;  // body-frame y velocity, positive to the left (m/s)
  double yaw_rad = 0.0;               // heading in the world frame, counter-clockwise (rad)
};

// What a vehicle hands the controller once per control step.
struct Observation {
  double time_s = 0.0;            // vehicle clock at the control step (s)
  double frame_time_s = 0.0;      // capture time of `frame` (s); <= time_s
  std::int64_t frame_index = -1;  // increasing camera frame counter; -1 before the first frame
  cv::Mat frame;                  // 8-bit BGR camera frame (may be reused by the vehicle next step)
  ImuReading imu;
  double reference_yaw_rad = 0.0;  // heading the flight should keep (initial heading, or to goal)
  // Increments whenever the vehicle was put somewhere else (a respawn after a collision, a new
  // flight): frames of an earlier segment are not this frame's past (no flow, no command history).
  std::int64_t segment = 0;
};

}  // namespace forestpilot
