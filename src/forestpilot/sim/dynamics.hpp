// AR.Drone-like vehicle dynamics: a pure, noise-free function of parameters and state.
//
// The onboard controller holds altitude and forward speed and tracks the commanded lateral
// velocity v* = u * max_lateral_speed_mps with a first-order lag of time constant lateral_tau_s
// and an acceleration limit:
//     a = clamp((v* - v) / tau, -a_max, a_max),   dv/dt = a.
// The body rolls with the lateral acceleration, roll = -atan(a / g) (REP 103: positive roll =
// right side down, so accelerating to the left lowers the left side); the camera rolls with it.
// Yaw changes at yaw_rate_radps (the slow drift the vehicle's yaw hold leaves; the simulator
// perturbs it, this function only integrates it). A command takes effect latency_s after it was
// sent: the pending commands are part of the state, so a planner can copy the state and predict.
#pragma once

#include <array>
#include <string>

#include "forestpilot/core/validity.hpp"

namespace forestpilot::sim {

struct VehicleParams {
  double forward_speed_mps = 1.0;        // held forward speed (m/s)
  double altitude_m = 1.5;               // held flight altitude (m)
  double max_lateral_speed_mps = 1.0;    // lateral speed for a command of 1 (m/s)
  double lateral_tau_s = 0.35;           // first-order lag of the lateral velocity tracking (s)
  double max_lateral_accel_mps2 = 2.5;   // acceleration limit (m/s^2)
  double latency_s = 0.1;                // command latency (s)
  double body_radius_m = 0.25;           // collision disc radius (m)
  double gravity_mps2 = 9.81;            // (m/s^2)
  double physics_dt_s = 0.005;           // integration step of the simulator (s)
  double yaw_drift_stddev_radps = 0.01;  // std of the initial yaw drift rate (rad/s)
  double yaw_drift_walk_radps = 0.002;   // random walk of the drift rate per sqrt(s) (rad/s)
  double yaw_drift_fade_s = 30.0;        // the drift rate fades back to 0 with this time (s)
  double yaw_hold_tau_s = 8.0;           // the heading hold pulls the yaw error back (s)
  double imu_velocity_noise_mps = 0.05;  // navdata lateral velocity noise std (m/s)
  double imu_velocity_bias_mps = 0.03;   // std of the per-flight navdata velocity bias (m/s)
  double imu_yaw_noise_rad = 0.01;       // navdata yaw noise std (rad)

  // Valid when every field is in range; otherwise the first offending field and why.
  Validity is_valid() const;
};

// Pending commands: a fixed-capacity queue so that copying a state allocates nothing.
struct CommandQueue {
  static constexpr int kCapacity = 32;
  std::array<double, kCapacity> command{};
  std::array<double, kCapacity> apply_time_s{};
  int head = 0;
  int size = 0;
};

struct VehicleState {
  double time_s = 0.0;
  double x_m = 0.0, y_m = 0.0;        // position in the ground plane (m)
  double z_m = 1.5;                   // altitude (m)
  double yaw_rad = 0.0;               // heading, counter-clockwise from +x (rad)
  double yaw_rate_radps = 0.0;        // current yaw drift rate (rad/s)
  double lateral_velocity_mps = 0.0;  // body-frame y velocity, positive left (m/s)
  double lateral_accel_mps2 = 0.0;    // body-frame y acceleration (m/s^2)
  double roll_rad = 0.0;              // REP 103 roll (rad), = -atan(a / g)
  double applied_command = 0.0;       // the command in effect (after latency)
  CommandQueue pending;
};

// Queues command u (clamped to [-1, 1]) sent at state.time_s; it takes effect at
// time_s + latency_s. When the queue is full the oldest pending command is applied at once.
void push_command(const VehicleParams& p, VehicleState& s, double u);

// Advances the state by dt_s (>= 0): applies the pending commands at their exact times and
// integrates lateral velocity and lateral distance exactly (piecewise ramp and exponential), in
// sub-steps of at most physics_dt_s for the heading (yaw at each sub-step's mid-point), so that
// without yaw drift the result does not depend on how a span of time is split into calls.
// Deterministic, no noise, no allocation.
void step_dynamics(const VehicleParams& p, VehicleState& s, double dt_s);

// Convenience for planners: push_command(u) then step_dynamics(dt_s).
inline void step_dynamics(const VehicleParams& p, VehicleState& s, double u, double dt_s) {
  push_command(p, s, u);
  step_dynamics(p, s, dt_s);
}

}  // namespace forestpilot::sim
