#include "forestpilot/sim/dynamics.hpp"

#include <algorithm>
#include <cmath>

#include "forestpilot/core/types.hpp"

namespace forestpilot::sim {

namespace {

// Integrates velocity, acceleration and position over h seconds with a constant target.
void integrate(const VehicleParams& p, VehicleState& s, double h) {
  const double target = s.applied_command * p.max_lateral_speed_mps;
  const double v0 = s.lateral_velocity_mps;
  double a = (target - v0) / p.lateral_tau_s;
  a = std::clamp(a, -p.max_lateral_accel_mps2, p.max_lateral_accel_mps2);
  // acceleration-limited segment first, then the exact exponential approach
  double v1 = v0;
  const double limit_v = target - a * p.lateral_tau_s;  // where the limit stops binding
  double t_lim = 0.0;
  if (std::abs(target - v0) / p.lateral_tau_s > p.max_lateral_accel_mps2) {
    t_lim = std::min(h, (limit_v - v0) / a);
    v1 = v0 + a * t_lim;
  }
  const double rest = h - t_lim;
  // lateral distance, integrated exactly: ramp, then exponential approach
  double lateral = v0 * t_lim + 0.5 * a * t_lim * t_lim;
  const double v_ramp = v1;
  if (rest > 0.0) {
    const double decay = std::exp(-rest / p.lateral_tau_s);
    v1 = target + (v_ramp - target) * decay;
    lateral += target * rest + (v_ramp - target) * p.lateral_tau_s * (1.0 - decay);
  }
  const double a_end = rest > 0.0 ? (target - v1) / p.lateral_tau_s : a;
  // position in the world frame, yaw at the mid-point of the step
  const double yaw_mid = s.yaw_rad + 0.5 * h * s.yaw_rate_radps;
  const double c = std::cos(yaw_mid), sn = std::sin(yaw_mid);
  s.x_m += h * p.forward_speed_mps * c - lateral * sn;
  s.y_m += h * p.forward_speed_mps * sn + lateral * c;
  s.yaw_rad += h * s.yaw_rate_radps;
  s.lateral_velocity_mps = v1;
  s.lateral_accel_mps2 = a_end;
  s.roll_rad = -std::atan(a_end / p.gravity_mps2);
  s.z_m = p.altitude_m;
  s.time_s += h;
}

}  // namespace

Validity VehicleParams::is_valid() const {
  if (!(forward_speed_mps >= 0.0)) return Invalid{"forward_speed_mps", "must be >= 0"};
  if (!(altitude_m > 0.0)) return Invalid{"altitude_m", "must be > 0"};
  if (!(max_lateral_speed_mps > 0.0)) return Invalid{"max_lateral_speed_mps", "must be > 0"};
  if (!(lateral_tau_s > 0.0)) return Invalid{"lateral_tau_s", "must be > 0"};
  if (!(max_lateral_accel_mps2 > 0.0)) return Invalid{"max_lateral_accel_mps2", "must be > 0"};
  if (!(latency_s >= 0.0 && latency_s <= 2.0)) return Invalid{"latency_s", "must be in [0, 2]"};
  if (!(body_radius_m > 0.0)) return Invalid{"body_radius_m", "must be > 0"};
  if (!(gravity_mps2 > 0.0)) return Invalid{"gravity_mps2", "must be > 0"};
  if (!(physics_dt_s > 0.0 && physics_dt_s <= 0.05))
    return Invalid{"physics_dt_s", "must be in (0, 0.05]"};
  if (!(yaw_drift_stddev_radps >= 0.0)) return Invalid{"yaw_drift_stddev_radps", "must be >= 0"};
  if (!(yaw_drift_walk_radps >= 0.0)) return Invalid{"yaw_drift_walk_radps", "must be >= 0"};
  if (!(yaw_drift_fade_s > 0.0)) return Invalid{"yaw_drift_fade_s", "must be > 0"};
  if (!(yaw_hold_tau_s > 0.0)) return Invalid{"yaw_hold_tau_s", "must be > 0"};
  if (!(imu_velocity_noise_mps >= 0.0)) return Invalid{"imu_velocity_noise_mps", "must be >= 0"};
  if (!(imu_velocity_bias_mps >= 0.0)) return Invalid{"imu_velocity_bias_mps", "must be >= 0"};
  if (!(imu_yaw_noise_rad >= 0.0)) return Invalid{"imu_yaw_noise_rad", "must be >= 0"};
  return {};
}

void push_command(const VehicleParams& p, VehicleState& s, double u) {
  CommandQueue& q = s.pending;
  if (q.size == CommandQueue::kCapacity) {
    s.applied_command = q.command[static_cast<std::size_t>(q.head)];
    q.head = (q.head + 1) % CommandQueue::kCapacity;
    --q.size;
  }
  const auto slot = static_cast<std::size_t>((q.head + q.size) % CommandQueue::kCapacity);
  q.command[slot] = clamp_command(u);
  q.apply_time_s[slot] = s.time_s + p.latency_s;
  ++q.size;
}

void step_dynamics(const VehicleParams& p, VehicleState& s, double dt_s) {
  const double t_end = s.time_s + dt_s;
  CommandQueue& q = s.pending;
  // commands due now (zero latency) take effect before integrating
  while (q.size > 0 && q.apply_time_s[static_cast<std::size_t>(q.head)] <= s.time_s) {
    s.applied_command = q.command[static_cast<std::size_t>(q.head)];
    q.head = (q.head + 1) % CommandQueue::kCapacity;
    --q.size;
  }
  while (s.time_s < t_end) {
    double next = std::min(t_end, s.time_s + p.physics_dt_s);
    if (q.size > 0) next = std::min(next, q.apply_time_s[static_cast<std::size_t>(q.head)]);
    const double h = next - s.time_s;
    if (h > 0.0) integrate(p, s, h);
    s.time_s = next;  // exact arrival at the event time
    while (q.size > 0 && q.apply_time_s[static_cast<std::size_t>(q.head)] <= s.time_s) {
      s.applied_command = q.command[static_cast<std::size_t>(q.head)];
      q.head = (q.head + 1) % CommandQueue::kCapacity;
      --q.size;
    }
    if (h <= 0.0 && q.size == 0 && next >= t_end) break;
  }
  s.time_s = t_end;
}

}  // namespace forestpilot::sim
