#include "forestpilot/control/flight_features.hpp"

#include <cassert>
#include <cmath>

namespace forestpilot {

double wrap_angle(double a) {
  a = std::fmod(a, 2.0 * M_PI);  // (-2pi, 2pi)
  if (a <= -M_PI) a += 2.0 * M_PI;
  if (a > M_PI) a -= 2.0 * M_PI;
  return a;
}

FlightFeatures::FlightFeatures(const FeatureLayout& layout) {
  auto offset_of = [&](std::string_view name) {
    const int g = layout.find_group(name);
    return g < 0 ? -1 : layout.offset(g);
  };
  history_offset_ = offset_of(kCommandHistory);
  drift_offset_ = offset_of(kDrift);
  yaw_offset_ = offset_of(kYawDeviation);
}

void FlightFeatures::reset() {
  ema_.fill(0.0);
}

void FlightFeatures::update(double command, double dt_s) {
  assert(dt_s >= 0.0);
  for (int k = 0; k < kCommandHistorySize; ++k) {
    const double alpha = 1.0 - std::exp(-dt_s / kCommandTimeConstants_s[k]);
    ema_[k] += alpha * (command - ema_[k]);
  }
}

void FlightFeatures::write(const Observation& obs, std::span<float> out) const {
  if (history_offset_ >= 0)
    for (int k = 0; k < kCommandHistorySize; ++k)
      out[history_offset_ + k] = static_cast<float>(ema_[k]);
  if (drift_offset_ >= 0) out[drift_offset_] = static_cast<float>(obs.imu.lateral_velocity_mps);
  if (yaw_offset_ >= 0)
    out[yaw_offset_] = static_cast<float>(wrap_angle(obs.imu.yaw_rad - obs.reference_yaw_rad));
}

}  // namespace forestpilot
