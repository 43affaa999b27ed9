// The simulated AR.Drone: one implementation of forestpilot::Vehicle (control/vehicle.hpp).
//
// The World and the vehicle parameters are fixed; SimVehicle holds what changes (VehicleState,
// clocks, noise generators, caches). Each control step of next_observation() advances the
// dynamics by control_period_s() in physics steps, checks the body disc against every obstacle
// after each step, renders the latest camera frame (camera rate from the world) and reads the
// noisy navdata. A collision is recorded (collisions_last_step()) and the vehicle is put back on
// a free spot further along the reference direction (never within respawn_clearance_m of an
// obstacle), and flight goes on, as the paper's tethered drone was put back.
//
// Determinism: every random draw comes from Rng(seed, purpose); the same world, options and
// command sequence give bit-identical frames and states. One SimVehicle per thread; the Renderer
// (immutable) may be shared between vehicles and threads.
//
//     sim::World world = sim::World::from_preset("dense", 3);
//     sim::SimVehicle drone(world, {.seed = 7});
//     Observation obs;
//     while (drone.next_observation(obs) && obs.time_s < 60) drone.send_command(pilot(obs));
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "forestpilot/control/vehicle.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/sim/dynamics.hpp"
#include "forestpilot/sim/renderer.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot::sim {

struct SimOptions {
  std::uint64_t seed = 0;  // flight seed: yaw drift, navdata and sensor noise
  int scenario = -1;       // arena scenario index (start, goal, obstacles); -1 = none
  double start_x_m = 0.0;  // start pose when scenario < 0
  double start_y_m = 0.0;
  double start_yaw_rad = 0.0;        // also the reference heading outdoors
  bool render = true;                // false: no camera frames (fast rollouts for planners)
  bool render_depth = false;         // ground-truth forward depth buffer of each frame
  bool render_ids = false;           // ground-truth obstacle id buffer of each frame
  bool free_start = false;           // outdoors: move the start ahead to a free spot (as a respawn)
  double respawn_ahead_m = 2.0;      // respawn at least this far ahead of the collision (m)
  double respawn_clearance_m = 1.5;  // free radius around a respawn spot (m)
  Validity is_valid() const;
};

struct CollisionEvent {
  std::int32_t obstacle_id = 0;
  ObstacleKind kind = ObstacleKind::tree;
  bool thin_tree = false;
  double time_s = 0.0;
  double x_m = 0.0, y_m = 0.0;                    // vehicle position at impact
  double obstacle_x_m = 0.0, obstacle_y_m = 0.0;  // obstacle anchor
  double respawn_x_m = 0.0, respawn_y_m = 0.0;    // where the vehicle was put back
};

class SimVehicle : public Vehicle, public GroundTruth {
 public:
  // Throws Error when options are invalid or the scenario does not exist. `renderer` may be
  // shared; if null one is built for `world` (10-50 ms: pass a shared one to make per-rollout
  // construction cheap). `world` must outlive this.
  SimVehicle(const World& world, const SimOptions& options,
             std::shared_ptr<const Renderer> renderer = nullptr);

  // First call: time 0, no motion. Then advances one control period. Returns false once an
  // arena flight reached or passed its goal (the observation is not filled then).
  bool next_observation(Observation& obs) override;
  void send_command(double lateral) override;
  double control_period_s() const override { return control_period_s_; }
  CameraSpec camera() const override;
  // Simulated time: it stands still while the controller thinks, so a step never stalls.
  double now_s() const override { return state_.time_s; }
  const GroundTruth* ground_truth() const override { return this; }

  // ---- GroundTruth ----
  PoseTruth pose() const override;
  std::span<const ContactTruth> contacts_last_step() const override { return last_contacts_; }

  // ---- ground truth (never for the learned policy) ----
  const VehicleState& state() const { return state_; }
  const VehicleParams& vehicle_params() const { return world_->params().vehicle; }
  const World& world() const { return *world_; }
  int scenario() const { return options_.scenario; }
  double reference_yaw_rad() const { return reference_yaw_rad_; }
  // Distance flown along the reference direction (m); respawn jumps are not counted.
  double distance_flown_m() const override { return distance_m_; }
  // Collisions of the last control step (usually none, at most one per physics step).
  const std::vector<CollisionEvent>& collisions_last_step() const { return last_collisions_; }
  int collision_count() const { return collision_count_; }
  bool goal_reached() const { return goal_reached_; }
  // Pose of the camera for the last frame, its depth (CV_32F, m) and id (CV_32S) buffers
  // (empty unless requested in the options).
  const CameraPose& frame_pose() const { return frame_pose_; }
  const cv::Mat& frame() const { return frame_; }
  const cv::Mat& depth() const { return depth_; }
  const cv::Mat& ids() const { return ids_; }
  // Obstacles whose footprint touches `rect` (procedural, explicit and this scenario's), through
  // this vehicle's tile cache.
  void obstacles_in(const Rect& rect, std::vector<Obstacle>& out);
  // Camera pose for a vehicle state: at the body, looking along the yaw, rolled with the body.
  static CameraPose camera_pose(const VehicleState& s);

 private:
  void physics_step(double dt_s);
  void check_collision();
  void respawn(double x, double y);
  void refresh_near();

  const World* world_;
  SimOptions options_;
  std::shared_ptr<const Renderer> renderer_;
  double control_period_s_;
  double camera_period_s_;
  VehicleState state_;
  double reference_yaw_rad_ = 0.0;
  double start_x_m_ = 0.0, start_y_m_ = 0.0, goal_distance_m_ = 0.0;
  double distance_m_ = 0.0;
  std::int64_t step_ = -1;
  std::int64_t frame_index_ = -1;
  Rng drift_rng_;
  Rng imu_rng_;
  double imu_bias_mps_ = 0.0;
  bool goal_reached_ = false;
  int collision_count_ = 0;
  std::vector<CollisionEvent> last_collisions_;
  std::vector<ContactTruth> last_contacts_;  // the same collisions, as GroundTruth gives them
  // obstacles near the vehicle (refreshed when it leaves the cached rectangle)
  std::vector<Obstacle> near_;
  Rect near_rect_{1, 0, 1, 0};
  std::vector<Obstacle> query_;
  RenderScratch scratch_;
  cv::Mat frame_, depth_, ids_;
  CameraPose frame_pose_;
  double frame_time_s_ = 0.0;
};

}  // namespace forestpilot::sim
