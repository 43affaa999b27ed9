#include "forestpilot/sim/sim_vehicle.hpp"

#include <cassert>
#include <cmath>
#include <limits>

#include "forestpilot/core/error.hpp"

namespace forestpilot::sim {

Validity SimOptions::is_valid() const {
  if (!std::isfinite(start_x_m)) return Invalid{"start_x_m", "must be finite"};
  if (!std::isfinite(start_y_m)) return Invalid{"start_y_m", "must be finite"};
  if (!std::isfinite(start_yaw_rad)) return Invalid{"start_yaw_rad", "must be finite"};
  if (!(respawn_ahead_m >= 0.0)) return Invalid{"respawn_ahead_m", "must be >= 0"};
  if (!(respawn_clearance_m >= 0.0)) return Invalid{"respawn_clearance_m", "must be >= 0"};
  if (scenario < -1) return Invalid{"scenario", "must be -1 (none) or a scenario index"};
  return {};
}

SimVehicle::SimVehicle(const World& world, const SimOptions& options,
                       std::shared_ptr<const Renderer> renderer)
    : world_(&world),
      options_(options),
      renderer_(std::move(renderer)),
      control_period_s_(1.0 / world.params().control_rate_hz),
      camera_period_s_(1.0 / world.params().camera.rate_hz),
      drift_rng_(options.seed, "sim/yaw-drift"),
      imu_rng_(options.seed, "sim/imu") {
  if (const Validity v = options.is_valid(); !v) throw Error("sim options: " + v.message());
  const VehicleParams& p = world.params().vehicle;
  if (options.scenario >= 0) {
    const Scenario& sc = world.scenario(options.scenario);  // throws when out of range
    start_x_m_ = sc.start_x_m;
    start_y_m_ = sc.start_y_m;
    reference_yaw_rad_ = std::atan2(sc.goal_y_m - sc.start_y_m, sc.goal_x_m - sc.start_x_m);
    goal_distance_m_ = std::hypot(sc.goal_x_m - sc.start_x_m, sc.goal_y_m - sc.start_y_m);
  } else {
    start_x_m_ = options.start_x_m;
    start_y_m_ = options.start_y_m;
    reference_yaw_rad_ = options.start_yaw_rad;
  }
  state_.x_m = start_x_m_;
  state_.y_m = start_y_m_;
  state_.z_m = p.altitude_m;
  state_.yaw_rad = reference_yaw_rad_;
  state_.yaw_rate_radps = drift_rng_.normal(0.0, p.yaw_drift_stddev_radps);
  imu_bias_mps_ = imu_rng_.normal(0.0, p.imu_velocity_bias_mps);
  if (options.render && !renderer_) renderer_ = std::make_shared<const Renderer>(world);
  if (options.scenario < 0 && options.free_start) {
    // outdoors a flight may start on a free spot, as a respawn does: the nearest one at or after
    // the requested start (the requested spot itself when it is free)
    respawn(start_x_m_ - options.respawn_ahead_m * std::cos(reference_yaw_rad_),
            start_y_m_ - options.respawn_ahead_m * std::sin(reference_yaw_rad_));
    start_x_m_ = state_.x_m;
    start_y_m_ = state_.y_m;
  }
}

CameraPose SimVehicle::camera_pose(const VehicleState& s) {
  return {s.x_m, s.y_m, s.z_m, s.yaw_rad, s.roll_rad};
}

void SimVehicle::obstacles_in(const Rect& rect, std::vector<Obstacle>& out) {
  scratch_.tiles.obstacles_in(*world_, rect, out, options_.scenario);
}

void SimVehicle::refresh_near() {
  const double margin = vehicle_params().body_radius_m + 0.5;
  const double x = state_.x_m, y = state_.y_m;
  if (x - margin >= near_rect_.xmin && x + margin <= near_rect_.xmax &&
      y - margin >= near_rect_.ymin && y + margin <= near_rect_.ymax)
    return;
  near_rect_ = {x - 8.0, x + 8.0, y - 8.0, y + 8.0};
  obstacles_in(near_rect_, near_);
}

void SimVehicle::check_collision() {
  refresh_near();
  const double r = vehicle_params().body_radius_m;
  const Obstacle* hit = nullptr;
  double worst = 0.0;
  for (const auto& o : near_) {
    const double c = clearance(o, state_.x_m, state_.y_m, state_.z_m) - r;
    if (c < worst || (c < 0.0 && !hit)) {
      if (!hit || c < worst) {
        hit = &o;
        worst = c;
      }
    }
  }
  if (!hit) return;
  CollisionEvent ev;
  ev.obstacle_id = hit->id;
  ev.kind = hit->kind;
  ev.thin_tree = hit->is_thin_tree();
  ev.time_s = state_.time_s;
  ev.x_m = state_.x_m;
  ev.y_m = state_.y_m;
  ev.obstacle_x_m = hit->x_m;
  ev.obstacle_y_m = hit->y_m;
  ++collision_count_;
  respawn(state_.x_m, state_.y_m);
  ev.respawn_x_m = state_.x_m;
  ev.respawn_y_m = state_.y_m;
  last_collisions_.push_back(ev);
  last_contacts_.push_back({ev.obstacle_id, to_string(ev.kind)});
}

void SimVehicle::respawn(double x, double y) {
  const double rx = std::cos(reference_yaw_rad_), ry = std::sin(reference_yaw_rad_);
  const double need = options_.respawn_clearance_m;
  static constexpr double kLateral[] = {0.0, 0.5, -0.5, 1.0, -1.0, 1.5, -1.5, 2.0, -2.0};
  for (int k = 0; k < 2000; ++k) {
    const double along = options_.respawn_ahead_m + 0.25 * k;
    for (const double lat : kLateral) {
      const double cx = x + along * rx - lat * ry, cy = y + along * ry + lat * rx;
      obstacles_in({cx - need - 0.01, cx + need + 0.01, cy - need - 0.01, cy + need + 0.01},
                   query_);
      bool free = true;
      for (const auto& o : query_) {
        if (footprint_clearance(o, cx, cy) < need) {
          free = false;
          break;
        }
      }
      if (!free) continue;
      state_.x_m = cx;
      state_.y_m = cy;
      state_.yaw_rad = reference_yaw_rad_;
      state_.lateral_velocity_mps = 0.0;
      state_.lateral_accel_mps2 = 0.0;
      state_.roll_rad = 0.0;
      state_.applied_command = 0.0;
      state_.pending = CommandQueue{};
      near_rect_ = {1, 0, 1, 0};
      return;
    }
  }
  throw Error("world '" + world_->params().name +
              "': no free respawn spot within 500 m; the forest is too dense for the body");
}

// The AR.Drone's heading hold (gyro and magnetometer) keeps the yaw near the reference: the drift
// rate wanders (a random walk that fades with yaw_drift_fade_s) and the hold pulls the heading
// error back with time constant yaw_hold_tau_s, so the yaw deviation stays a few degrees.

void SimVehicle::physics_step(double dt_s) {
  const VehicleParams& p = vehicle_params();
  state_.yaw_rate_radps += p.yaw_drift_walk_radps * std::sqrt(dt_s) * drift_rng_.normal() -
                           state_.yaw_rate_radps * dt_s / p.yaw_drift_fade_s;
  const double x0 = state_.x_m, y0 = state_.y_m;
  step_dynamics(p, state_, dt_s);
  state_.yaw_rad -=
      std::remainder(state_.yaw_rad - reference_yaw_rad_, 2.0 * M_PI) * dt_s / p.yaw_hold_tau_s;
  distance_m_ += (state_.x_m - x0) * std::cos(reference_yaw_rad_) +
                 (state_.y_m - y0) * std::sin(reference_yaw_rad_);
  check_collision();
}

bool SimVehicle::next_observation(Observation& obs) {
  if (goal_reached_) return false;
  last_collisions_.clear();
  last_contacts_.clear();
  ++step_;
  const double t_end = static_cast<double>(step_) * control_period_s_;
  const double dt_max = vehicle_params().physics_dt_s;
  // camera frames due in (t_prev, t_end]: keep the state of the last one
  const auto cam_k = [&](double t) {
    return static_cast<std::int64_t>(std::floor(t / camera_period_s_ + 1e-9));
  };
  const std::int64_t last_cam = cam_k(t_end);
  VehicleState cam_state = state_;
  bool new_frame = step_ == 0;
  while (state_.time_s < t_end - 1e-12) {
    double h = std::min(dt_max, t_end - state_.time_s);
    const std::int64_t next_k = cam_k(state_.time_s) + 1;
    const double next_cam = static_cast<double>(next_k) * camera_period_s_;
    if (next_k <= last_cam && next_cam < state_.time_s + h) h = next_cam - state_.time_s;
    physics_step(h);
    if (next_k <= last_cam && std::abs(state_.time_s - next_cam) < 1e-9) {
      state_.time_s = next_cam;
      cam_state = state_;
      new_frame = true;
    }
  }
  state_.time_s = t_end;
  if (options_.scenario >= 0) {
    const double progress = (state_.x_m - start_x_m_) * std::cos(reference_yaw_rad_) +
                            (state_.y_m - start_y_m_) * std::sin(reference_yaw_rad_);
    if (progress >= goal_distance_m_) {
      goal_reached_ = true;
      return false;
    }
  }
  if (new_frame) {
    frame_index_ = cam_k(cam_state.time_s);
    frame_time_s_ = static_cast<double>(frame_index_) * camera_period_s_;
    frame_pose_ = camera_pose(cam_state);
    if (options_.render) {
      RenderBuffers buffers;
      if (options_.render_depth) buffers.depth_m = &depth_;
      if (options_.render_ids) buffers.ids = &ids_;
      const std::uint64_t noise =
          derive_seed(options_.seed, "sim/frame", static_cast<std::uint64_t>(frame_index_));
      renderer_->render(frame_pose_, options_.scenario, noise, scratch_, frame_, buffers);
    }
  }
  const VehicleParams& p = vehicle_params();
  obs.time_s = state_.time_s;
  obs.frame_time_s = frame_time_s_;
  obs.frame_index = frame_index_;
  obs.frame = frame_;
  obs.imu.lateral_velocity_mps =
      state_.lateral_velocity_mps + imu_bias_mps_ + imu_rng_.normal(0.0, p.imu_velocity_noise_mps);
  obs.imu.yaw_rad = state_.yaw_rad + imu_rng_.normal(0.0, p.imu_yaw_noise_rad);
  obs.reference_yaw_rad = reference_yaw_rad_;
  obs.segment = collision_count_;  // every collision puts the vehicle back: a new segment
  return true;
}

CameraSpec SimVehicle::camera() const {
  return world_->params().camera.spec();
}

PoseTruth SimVehicle::pose() const {
  return {state_.x_m, state_.y_m, state_.yaw_rad, state_.lateral_velocity_mps, state_.roll_rad};
}

void SimVehicle::send_command(double lateral) {
  push_command(vehicle_params(), state_, lateral);
}

}  // namespace forestpilot::sim
