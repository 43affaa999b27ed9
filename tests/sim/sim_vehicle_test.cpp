// Tests src/forestpilot/sim/sim_vehicle.cpp.
#include "forestpilot/sim/sim_vehicle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <thread>
#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot::sim {
namespace {

// A calm test world: no yaw drift, explicit obstacles only.
WorldParams calm_params() {
  WorldParams p;
  p.name = "calm";
  p.camera.width = 160;
  p.camera.height = 120;
  p.vehicle.yaw_drift_stddev_radps = 0.0;
  p.vehicle.yaw_drift_walk_radps = 0.0;
  p.vehicle.forward_speed_mps = 1.0;
  p.appearance = make_appearance("park", 1);
  return p;
}

Obstacle tree(double x, double y, double r) {
  Obstacle o;
  o.kind = ObstacleKind::tree;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_max_m = 10.0;
  return o;
}

Obstacle branch(double x, double y0, double y1, double z, double r) {
  Obstacle o;
  o.kind = ObstacleKind::branch;
  o.x0_m = o.x1_m = o.x_m = x;
  o.y0_m = y0;
  o.y1_m = y1;
  o.y_m = 0.5 * (y0 + y1);
  o.z0_m = o.z1_m = z;
  o.z_min_m = z - r;
  o.z_max_m = z + r;
  o.radius_m = r;
  return o;
}

// Flies straight for `seconds` with zero commands; returns all collisions.
std::vector<CollisionEvent> fly(const World& w, double seconds, SimVehicle** out = nullptr) {
  SimOptions o;
  o.render = false;
  static std::unique_ptr<SimVehicle> keep;
  keep = std::make_unique<SimVehicle>(w, o);
  std::vector<CollisionEvent> all;
  Observation obs;
  while (keep->next_observation(obs) && obs.time_s < seconds) {
    for (const auto& e : keep->collisions_last_step()) all.push_back(e);
    keep->send_command(0.0);
  }
  if (out) *out = keep.get();
  return all;
}

TEST(Collisions, HeadOnReportsIdKindAndTime) {
  const World w(calm_params(), {tree(5.0, 0.0, 0.3)}, {}, 1);
  SimVehicle* v = nullptr;
  const auto ev = fly(w, 8.0, &v);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].obstacle_id, w.explicit_obstacles()[0].id);
  EXPECT_EQ(ev[0].kind, ObstacleKind::tree);
  EXPECT_FALSE(ev[0].thin_tree);
  // contact when the disc touches the trunk: x = 5 - 0.3 - 0.25, at 1 m/s
  EXPECT_NEAR(ev[0].x_m, 4.45, 0.01);
  EXPECT_NEAR(ev[0].time_s, 4.45, 0.01);
  // put back further along, never within 1.5 m, and flight goes on
  EXPECT_GE(footprint_clearance(w.explicit_obstacles()[0], v->state().x_m, v->state().y_m), 1.5);
  EXPECT_GT(v->state().x_m, 6.0);
  // the respawn jump is not flown distance: about 8 s at 1 m/s
  EXPECT_NEAR(v->distance_flown_m(), 8.0, 0.15);
}

TEST(Collisions, GrazingHitsAndNearMissDoesNot) {
  const double r = 0.2, body = calm_params().vehicle.body_radius_m;
  const World graze(calm_params(), {tree(5.0, r + body - 0.02, r)}, {}, 1);
  EXPECT_EQ(fly(graze, 8.0).size(), 1u);
  const World miss(calm_params(), {tree(5.0, r + body + 0.02, r)}, {}, 1);
  EXPECT_EQ(fly(miss, 8.0).size(), 0u);
}

TEST(Collisions, ThinTree) {
  const World w(calm_params(), {tree(5.0, 0.1, 0.04)}, {}, 1);
  const auto ev = fly(w, 8.0);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_TRUE(ev[0].thin_tree);
}

TEST(Collisions, BranchAtFlightHeightButNotAboveIt) {
  const double alt = calm_params().vehicle.altitude_m;
  // the body is a disc at the flight altitude: a branch within its radius of that height hits
  const World low(calm_params(), {branch(5.0, -1.5, 1.5, alt + 0.02, 0.03)}, {}, 1);
  const auto ev = fly(low, 8.0);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, ObstacleKind::branch);
  const World high(calm_params(), {branch(5.0, -1.5, 1.5, alt + 0.5, 0.03)}, {}, 1);
  EXPECT_EQ(fly(high, 8.0).size(), 0u);
}

TEST(Collisions, NoneOnAFreePath) {
  std::vector<Obstacle> side;
  for (int i = 0; i < 20; ++i) {
    side.push_back(tree(2.0 + i, 1.0, 0.3));
    side.push_back(tree(2.5 + i, -1.0, 0.3));
  }
  const World w(calm_params(), side, {}, 1);
  EXPECT_EQ(fly(w, 20.0).size(), 0u);
}

TEST(Collisions, RespawnsInAProceduralForestAreFree) {
  const World w = World::from_preset("dense", 2);
  SimOptions o;
  o.render = false;
  SimVehicle v(w, o);
  Observation obs;
  int hits = 0;
  std::vector<Obstacle> near;
  while (v.next_observation(obs) && obs.time_s < 120.0) {
    for (const auto& e : v.collisions_last_step()) {
      ++hits;
      EXPECT_GT(e.respawn_x_m, e.x_m + 1.9);  // further along the reference (+x)
      w.obstacles_in({e.respawn_x_m - 2, e.respawn_x_m + 2, e.respawn_y_m - 2, e.respawn_y_m + 2},
                     near);
      for (const auto& ob : near)
        EXPECT_GE(footprint_clearance(ob, e.respawn_x_m, e.respawn_y_m), 1.5);
    }
    v.send_command(0.0);
  }
  EXPECT_GT(hits, 3);  // straight flight through a dense forest hits things
  EXPECT_EQ(hits, v.collision_count());
}

TEST(SimVehicle, ArenaEndsAtTheGoalAndReferencesIt) {
  WorldParams p = calm_params();
  p.arena = true;
  Scenario sc;
  sc.start_x_m = 1.0;
  sc.start_y_m = 1.0;
  sc.goal_x_m = 4.0;
  sc.goal_y_m = 4.0;
  const World w(p, {}, {sc}, 1);
  SimOptions o;
  o.scenario = 0;
  o.render = false;
  SimVehicle v(w, o);
  Observation obs;
  int steps = 0;
  while (v.next_observation(obs)) {
    EXPECT_NEAR(obs.reference_yaw_rad, std::atan2(3.0, 3.0), 1e-12);
    v.send_command(0.0);
    ++steps;
    ASSERT_LT(steps, 1000);
  }
  EXPECT_TRUE(v.goal_reached());
  EXPECT_NEAR(steps * v.control_period_s(), std::hypot(3.0, 3.0) / p.vehicle.forward_speed_mps,
              0.11);
  EXPECT_THROW(SimVehicle(w, SimOptions{.scenario = 3}), Error);
}

TEST(SimVehicle, LatencyDelaysTheCommandedMotion) {
  const World w(calm_params(), {}, {}, 1);
  SimOptions o;
  o.render = false;
  SimVehicle v(w, o);
  Observation obs;
  v.next_observation(obs);
  v.send_command(1.0);
  // the control period is 0.1 s, the latency 0.1 s: nothing moves during the first period
  v.next_observation(obs);
  EXPECT_EQ(v.state().lateral_velocity_mps, 0.0);
  v.next_observation(obs);
  EXPECT_GT(v.state().lateral_velocity_mps, 0.05);
  EXPECT_LT(v.state().roll_rad, 0.0);  // rolling into the left turn
}

TEST(SimVehicle, PlannerPredictionWithStepDynamicsMatchesTheFlight) {
  const World w(calm_params(), {}, {}, 1);
  SimOptions o;
  o.render = false;
  SimVehicle v(w, o);
  Observation obs;
  v.next_observation(obs);
  for (int i = 0; i < 20; ++i) {
    const double u = std::sin(0.7 * i);
    v.send_command(u);
    VehicleState predicted = v.state();  // what an expert would copy and roll forward
    step_dynamics(v.vehicle_params(), predicted, v.control_period_s());
    v.next_observation(obs);
    EXPECT_NEAR(predicted.x_m, v.state().x_m, 1e-9) << i;
    EXPECT_NEAR(predicted.y_m, v.state().y_m, 1e-9) << i;
    EXPECT_NEAR(predicted.lateral_velocity_mps, v.state().lateral_velocity_mps, 1e-9) << i;
  }
  EXPECT_GT(std::abs(v.state().y_m), 0.05);
}

TEST(SimVehicle, YawHoldKeepsTheDriftSmallButPresent) {
  WorldParams p = calm_params();
  p.vehicle.yaw_drift_stddev_radps = 0.01;
  p.vehicle.yaw_drift_walk_radps = 0.004;
  const World w(p, {}, {}, 1);
  SimOptions o;
  o.render = false;
  o.seed = 5;
  SimVehicle v(w, o);
  Observation obs;
  double worst = 0.0, sum = 0.0;
  int n = 0;
  while (v.next_observation(obs) && obs.time_s < 600.0) {
    worst = std::max(worst, std::abs(v.state().yaw_rad));
    sum += std::abs(obs.imu.yaw_rad - v.state().yaw_rad);
    ++n;
    v.send_command(0.0);
  }
  EXPECT_GT(worst, 0.005);  // it drifts
  EXPECT_LT(worst, 0.3);    // but the hold keeps it within degrees
  EXPECT_NEAR(sum / n, 0.01 * std::sqrt(2.0 / 3.14159265358979), 0.002);  // navdata yaw noise
}

TEST(SimVehicle, ObservationsCarryFramesAndNoisyNavdata) {
  const World w = World::from_preset("park", 3);
  SimOptions o;
  o.render_ids = true;
  o.render_depth = true;
  SimVehicle v(w, o);
  Observation obs;
  ASSERT_TRUE(v.next_observation(obs));
  EXPECT_EQ(obs.frame.cols, 320);
  EXPECT_EQ(obs.frame.type(), CV_8UC3);
  EXPECT_EQ(obs.frame_index, 0);
  EXPECT_EQ(v.ids().type(), CV_32SC1);
  EXPECT_EQ(v.depth().type(), CV_32FC1);
  double err = 0.0;
  for (int i = 0; i < 30; ++i) {
    v.send_command(0.5);
    ASSERT_TRUE(v.next_observation(obs));
    EXPECT_LE(obs.frame_time_s, obs.time_s + 1e-12);
    err += std::abs(obs.imu.lateral_velocity_mps - v.state().lateral_velocity_mps);
  }
  EXPECT_GT(err, 0.0);       // noisy
  EXPECT_LT(err, 30 * 0.3);  // but close
  // 15 Hz camera, 10 Hz control: after 3 s the 45th frame
  EXPECT_EQ(obs.frame_index, 45);
}

// FNV-1a over a matrix's bytes.
std::uint64_t hash_of(const cv::Mat& m) {
  std::uint64_t h = 1469598103934665603ULL;
  for (int r = 0; r < m.rows; ++r) {
    const auto* p = m.ptr<std::uint8_t>(r);
    for (std::size_t i = 0; i < m.cols * m.elemSize(); ++i) h = (h ^ p[i]) * 1099511628211ULL;
  }
  return h;
}

// One flight: per-step state and hashes of the frame and the id buffer.
struct Trace {
  std::vector<double> xs, ys, rolls;
  std::vector<std::uint64_t> frame_sums, id_sums;
};

Trace trace(const World& w, const std::shared_ptr<const Renderer>& renderer) {
  SimOptions o;
  o.seed = 42;
  o.render_ids = true;
  SimVehicle v(w, o, renderer);
  Trace t;
  Observation obs;
  for (int i = 0; i < 40 && v.next_observation(obs); ++i) {
    v.send_command(std::sin(0.3 * i));
    t.xs.push_back(v.state().x_m);
    t.ys.push_back(v.state().y_m);
    t.rolls.push_back(v.state().roll_rad);
    t.frame_sums.push_back(hash_of(obs.frame));
    t.id_sums.push_back(hash_of(v.ids()));
  }
  return t;
}

void expect_same(const Trace& a, const Trace& b) {
  ASSERT_EQ(a.xs.size(), b.xs.size());
  for (std::size_t i = 0; i < a.xs.size(); ++i) {
    EXPECT_EQ(a.xs[i], b.xs[i]);
    EXPECT_EQ(a.ys[i], b.ys[i]);
    EXPECT_EQ(a.rolls[i], b.rolls[i]);
    EXPECT_EQ(a.frame_sums[i], b.frame_sums[i]);
    EXPECT_EQ(a.id_sums[i], b.id_sums[i]);
  }
}

TEST(Determinism, SameWorldSeedAndCommandsGiveIdenticalRunsOnOneAndTwoThreads) {
  const World w = World::from_preset("dense", 3);
  const auto shared = std::make_shared<const Renderer>(w);
  const Trace one = trace(w, nullptr);
  const Trace again = trace(w, shared);
  expect_same(one, again);
  Trace t1, t2;
  std::thread a([&] { t1 = trace(w, shared); });
  std::thread b([&] { t2 = trace(w, shared); });
  a.join();
  b.join();
  expect_same(one, t1);
  expect_same(one, t2);
  // and a different world seed gives a different flight
  const World other = World::from_preset("dense", 4);
  const Trace o = trace(other, nullptr);
  EXPECT_NE(o.frame_sums[5], one.frame_sums[5]);
}

}  // namespace
}  // namespace forestpilot::sim
