// The 9 flight features of the paper, appended after the visual features:
//
//   command_history (7): exponential moving averages of the executed lateral command with time
//       constants tau = 0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4 s; each control step of length dt does
//       e += (1 - exp(-dt / tau)) (u - e); all zero at the start of a flight.
//   drift (1): lateral velocity in the body frame as the IMU/navdata reports it (m/s, + left).
//   yaw_deviation (1): yaw minus the reference heading, wrapped to (-pi, pi] (rad, + left).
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

  // Writes the flight features for `obs` into their place in the full vector `out` (size dim()).
  void write(const Observation& obs, std::span<float> out) const;

  const std::array<double, kCommandHistorySize>& history() const { return ema_; }

 private:
  std::array<double, kCommandHistorySize> ema_{};
  int history_offset_ = -1;
  int drift_offset_ = -1;
  int yaw_offset_ = -1;
};

}  // namespace forestpilot
