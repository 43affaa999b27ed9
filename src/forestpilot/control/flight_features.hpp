// The 9 flight features of the paper, appended after the visual features:
//
//   command_history (7): exponential moving averages of the executed lateral command with time
//       constants tau = 0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4 s; each control step of length dt does
//       e += (1 - exp(-dt / tau)) (u - e); all zero at the start of a flight.
//   drift (1): lateral velocity in the body frame as the IMU/navdata reports it (m/s, + left).
//   yaw_deviation (1): yaw minus the reference heading, wrapped to (-pi, pi] (rad, + left).
//
// Latency compensation (beyond the paper, docs/beyond.md; the layout's ahead_*_<L>s groups): a
// command takes effect L seconds after it is sent, so the features also say where the flight
// will be then:
//   ahead_command_history (7): each average advanced by L holding the last executed command,
//       e + (1 - exp(-L / tau)) (u_last - e);
//   ahead_drift (1): the drift extrapolated by L at its rate of change, v + L * a, where a is the
//       exponential average (time constant 0.2 s) of the drift's finite differences.
#pragma once

#include <array>
#include <span>

#include "forestpilot/core/types.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

inline constexpr std::array<double, kCommandHistorySize> kCommandTimeConstants_s = {
    0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4};

// Wraps an angle to (-pi, pi] (rad).
double wrap_angle(double a);

class FlightFeatures {
 public:
  // Writes into the flight groups that `layout` holds (command_history, drift, yaw_deviation).
  explicit FlightFeatures(const FeatureLayout& layout);

  // Start of a flight segment: all averages back to zero.
  void reset();

  // One control step of length dt_s in which the vehicle executed `command`.
  void update(double command, double dt_s);
  // The navdata drift of a new observation, dt_s after the previous one (the first of a segment:
  // any dt_s): its rate of change, for ahead_drift. Without ahead groups this does nothing.
  void observe_drift(double drift_mps, double dt_s);

  // Writes the flight features for `obs` into their place in the full vector `out` (size dim()).
  void write(const Observation& obs, std::span<float> out) const;

  const std::array<double, kCommandHistorySize>& history() const { return ema_; }

 private:
  std::array<double, kCommandHistorySize> ema_{};
  int history_offset_ = -1;
  int drift_offset_ = -1;
  int yaw_offset_ = -1;
  // latency compensation
  double lookahead_s_ = 0.0;
  std::array<double, kCommandHistorySize> ahead_alpha_{};
  int ahead_history_offset_ = -1;
  int ahead_drift_offset_ = -1;
  double last_command_ = 0.0;
  double last_drift_mps_ = 0.0;
  double drift_rate_mps2_ = 0.0;
  bool has_drift_ = false;
};

}  // namespace forestpilot
