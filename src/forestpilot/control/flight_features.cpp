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
  for (int g = 0; g < static_cast<int>(layout.groups().size()); ++g) {
    const std::string& name = layout.groups()[g].name;
    if (const auto s = seconds_of_group(name, kAheadHistoryPrefix)) {
      lookahead_s_ = *s;
      ahead_history_offset_ = layout.offset(g);
    } else if (const auto d = seconds_of_group(name, kAheadDriftPrefix)) {
      lookahead_s_ = *d;
      ahead_drift_offset_ = layout.offset(g);
    }
  }
  // each average's step towards the last command over the lookahead: fixed by the layout
  for (int k = 0; k < kCommandHistorySize; ++k)
    ahead_alpha_[k] = 1.0 - std::exp(-lookahead_s_ / kCommandTimeConstants_s[k]);
}

void FlightFeatures::reset() {
  ema_.fill(0.0);
  last_command_ = 0.0;
  drift_rate_mps2_ = 0.0;
  has_drift_ = false;
}

void FlightFeatures::observe_drift(double drift_mps, double dt_s) {
  if (ahead_drift_offset_ < 0) return;
  constexpr double kRateTau_s = 0.2;
  if (has_drift_ && dt_s > 0.0) {
    const double rate = (drift_mps - last_drift_mps_) / dt_s;
    drift_rate_mps2_ += (1.0 - std::exp(-dt_s / kRateTau_s)) * (rate - drift_rate_mps2_);
  }
  last_drift_mps_ = drift_mps;
  has_drift_ = true;
}

void FlightFeatures::update(double command, double dt_s) {
  assert(dt_s >= 0.0);
  for (int k = 0; k < kCommandHistorySize; ++k) {
    const double alpha = 1.0 - std::exp(-dt_s / kCommandTimeConstants_s[k]);
    ema_[k] += alpha * (command - ema_[k]);
  }
  last_command_ = command;
}

void FlightFeatures::write(const Observation& obs, std::span<float> out) const {
  if (history_offset_ >= 0)
    for (int k = 0; k < kCommandHistorySize; ++k)
      out[history_offset_ + k] = static_cast<float>(ema_[k]);
  if (drift_offset_ >= 0) out[drift_offset_] = static_cast<float>(obs.imu.lateral_velocity_mps);
  if (yaw_offset_ >= 0)
    out[yaw_offset_] = static_cast<float>(wrap_angle(obs.imu.yaw_rad - obs.reference_yaw_rad));
  if (ahead_history_offset_ >= 0)
    for (int k = 0; k < kCommandHistorySize; ++k)
      out[ahead_history_offset_ + k] =
          static_cast<float>(ema_[k] + ahead_alpha_[k] * (last_command_ - ema_[k]));
  if (ahead_drift_offset_ >= 0)
    out[ahead_drift_offset_] =
        static_cast<float>(obs.imu.lateral_velocity_mps + lookahead_s_ * drift_rate_mps2_);
}

}  // namespace forestpilot
