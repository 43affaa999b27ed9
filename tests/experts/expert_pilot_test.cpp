// Tests src/forestpilot/experts/expert_pilot.cpp.
#include "forestpilot/experts/expert_pilot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

sim::Obstacle tree(double x, double y, double r) {
  sim::Obstacle o;
  o.kind = sim::ObstacleKind::tree;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_min_m = 0.0;
  o.z_max_m = 8.0;
  return o;
}

// The dense preset's vehicle and camera without its forest (and without yaw drift), plus
// `trees` (ids 1, 2, ... in order).
sim::World test_world(std::vector<sim::Obstacle> trees, double hfov_deg = 93.0) {
  sim::WorldParams p = sim::World::from_preset("dense", 1).params();
  p.populations.clear();
  p.camera.hfov_deg = hfov_deg;
  p.vehicle.yaw_drift_stddev_radps = 0.0;
  p.vehicle.yaw_drift_walk_radps = 0.0;
  return sim::World(p, std::move(trees), {}, 1);
}

sim::SimOptions fast() {
  sim::SimOptions o;
  o.render = false;
  return o;
}

ExpertOptions with_knowledge(ExpertKnowledge k) {
  ExpertOptions o;
  o.knowledge = k;
  return o;
}

struct FlightResult {
  double path_m = 0.0;
  int collisions = 0;
  double y_at_m = 0.0;  // lateral position when x first passed `at_x`
  std::vector<double> commands;
};

// Flies `expert` for `steps` control steps (the vehicle executes its commands).
FlightResult fly(sim::SimVehicle& v, ExpertPilot& expert, int steps, double at_x = 1e9) {
  FlightResult r;
  Observation obs;
  double px = v.state().x_m, py = v.state().y_m;
  bool passed = false;
  int last = 0;
  for (int i = 0; i < steps && v.next_observation(obs); ++i) {
    if (v.collision_count() != last) {
      last = v.collision_count();
      expert.reset();
    } else {
      r.path_m += std::hypot(v.state().x_m - px, v.state().y_m - py);
    }
    px = v.state().x_m;
    py = v.state().y_m;
    if (!passed && v.state().x_m >= at_x) {
      passed = true;
      r.y_at_m = v.state().y_m;
    }
    const double u = expert.decide({obs, {}, 0.0});
    r.commands.push_back(u);
    v.send_command(u);
  }
  r.collisions = v.collision_count();
  return r;
}

TEST(ExpertOptions, ValidationNamesTheField) {
  EXPECT_TRUE(ExpertOptions{}.is_valid());
  ExpertOptions o;
  o.command_levels = 10;
  EXPECT_EQ(o.is_valid().message(), "command_levels must be odd and in [3, 41]");
  o = {};
  o.blend_temperature = -0.1;
  EXPECT_EQ(o.is_valid().message(), "blend_temperature must be in [0, 100]");
  o = {};
  o.switch_s = 3.0;  // beyond the horizon
  EXPECT_EQ(o.is_valid().message(), "switch_s must be in (0, horizon_s]");
  o = {};
  o.overcorrection_gain = 0.0;
  EXPECT_EQ(o.is_valid().message(), "overcorrection_gain must be in (0, 10]");
  const sim::World world = test_world({});
  sim::SimVehicle v(world, fast());
  EXPECT_THROW(ExpertPilot(v, o), Error);
  EXPECT_EQ(parse_expert_knowledge("full-map"), ExpertKnowledge::full_map);
  EXPECT_THROW(parse_expert_knowledge("psychic"), Error);
}

TEST(ExpertPilot, FliesStraightInTheOpen) {
  const sim::World world = test_world({});
  sim::SimVehicle v(world, fast());
  ExpertPilot expert(v);
  const FlightResult r = fly(v, expert, 100);
  for (const double u : r.commands) EXPECT_EQ(u, 0.0);
  EXPECT_EQ(r.collisions, 0);
}

// A tree dead ahead, and a second one next to it on one side: the expert passes on the other.
TEST(ExpertPilot, SteersAwayFromATreeAheadOnTheSideWithMoreRoom) {
  for (const double side : {1.0, -1.0}) {
    for (const auto k : {ExpertKnowledge::visible, ExpertKnowledge::full_map}) {
      const sim::World world = test_world({tree(5.0, 0.0, 0.2), tree(5.2, 0.9 * side, 0.2)});
      sim::SimVehicle v(world, fast());
      ExpertPilot expert(v, with_knowledge(k));
      const FlightResult r = fly(v, expert, 60, 5.0);
      EXPECT_EQ(r.collisions, 0) << to_string(k);
      // passes on the far side of the dead-ahead tree, clear of it
      EXPECT_LT(r.y_at_m * side, -0.45) << to_string(k) << " side " << side;
      // 2 s in (3 m before the tree) the command points away from the crowded side
      ASSERT_GT(r.commands.size(), 20u);
      EXPECT_LT(r.commands[20] * side, -0.1) << to_string(k) << " side " << side;
    }
  }
}

// The plan blends the candidates' first commands by cost: it falls between the command levels,
// and a mirrored situation gives exactly the mirrored commands. blend_temperature = 0 keeps the
// cheapest candidate's command, always one of the levels.
TEST(ExpertPilot, BlendedCommandsFallBetweenTheLevelsAndMirrorExactly) {
  auto commands = [](double side, double temperature) {
    const sim::World world = test_world({tree(5.0, 0.3 * side, 0.2)});
    sim::SimVehicle v(world, fast());
    ExpertOptions o;
    o.blend_temperature = temperature;
    ExpertPilot expert(v, o);
    return fly(v, expert, 40).commands;
  };
  auto on_a_level = [](double u) {  // the default 11 levels: multiples of 0.2
    return std::abs(u * 5.0 - std::round(u * 5.0)) < 1e-9;
  };
  const std::vector<double> left = commands(1.0, 0.05), right = commands(-1.0, 0.05);
  ASSERT_EQ(left.size(), right.size());
  int between = 0;
  double strongest = 0.0;
  for (std::size_t k = 0; k < left.size(); ++k) {
    EXPECT_EQ(left[k], -right[k]) << "step " << k;
    between += on_a_level(left[k]) ? 0 : 1;
    strongest = std::max(strongest, -left[k]);  // away from the tree on the left: negative
  }
  EXPECT_GT(between, 10);
  EXPECT_GT(strongest, 0.3);
  for (const double u : commands(1.0, 0.0)) EXPECT_TRUE(on_a_level(u)) << u;
}

TEST(ExpertPilot, NoCollisionOver300mOfDense) {
  // measured: 0 collisions over 6 km (3 seeds x 2 km) with either knowledge
  for (const auto k : {ExpertKnowledge::full_map, ExpertKnowledge::visible}) {
    const sim::World world = sim::World::from_preset("dense", 11);
    sim::SimOptions so = fast();
    so.seed = 4;
    sim::SimVehicle v(world, so);
    ExpertPilot expert(v, with_knowledge(k));
    const FlightResult r = fly(v, expert, 2100);  // 210 s at 1.5 m/s
    EXPECT_GT(r.path_m, 300.0);
    EXPECT_EQ(r.collisions, 0) << to_string(k);
  }
}

TEST(ExpertPilot, NoCollisionOver100mOfDenseWithIdBuffers) {
  // rendering the 640x360 frames costs a few seconds; measured: 0 collisions over 2.1 km
  const sim::World world = sim::World::from_preset("dense", 12);
  sim::SimOptions so;
  so.seed = 5;
  so.render_ids = true;
  sim::SimVehicle v(world, so);
  ExpertPilot expert(v);
  const FlightResult r = fly(v, expert, 700);
  EXPECT_GT(r.path_m, 100.0);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GT(expert.last_decision().known_obstacles, 0);
}

TEST(ExpertPilot, VisibleKnowledgeIgnoresWhatTheCameraHasNotSeen) {
  // narrow camera (40 deg): the tree ahead-left at 34 deg is out of view, the one behind too
  const sim::World world = test_world({tree(1.5, 1.0, 0.2), tree(-1.5, 0.0, 0.2)}, 40.0);
  sim::SimVehicle v(world, fast());
  Observation obs;
  ASSERT_TRUE(v.next_observation(obs));
  ExpertPilot seeing(v);
  ExpertPilot knowing(v, with_knowledge(ExpertKnowledge::full_map));
  seeing.observe();
  EXPECT_FALSE(seeing.knows(1));
  EXPECT_FALSE(seeing.knows(2));
  EXPECT_EQ(seeing.known_count(), 0);
  // full left runs into the unseen tree: only the full-map expert knows
  EXPECT_TRUE(knowing.imminent_collision(1.0));
  EXPECT_FALSE(seeing.imminent_collision(1.0));
}

TEST(ExpertPilot, VisibleKnowledgeRemembersForMemorySeconds) {
  // the tree is in the narrow view from the start and leaves it as the vehicle flies past
  const sim::World world = test_world({tree(6.0, 0.8, 0.2)}, 40.0);
  sim::SimVehicle v(world, fast());
  ExpertOptions remember;
  remember.memory_s = 3.0;
  ExpertOptions forget;
  forget.memory_s = 0.0;
  ExpertPilot a(v, remember), b(v, forget);
  Observation obs;
  while (v.next_observation(obs) && v.state().x_m < 5.0) {
    a.observe();
    b.observe();
    v.send_command(0.0);  // straight on, 0.35 m clear of the tree
  }
  // out of view now (edge at ~30 deg > 20 deg), 1 m ahead and 0.8 m to the left
  EXPECT_TRUE(a.knows(1));
  EXPECT_FALSE(b.knows(1));
  EXPECT_TRUE(a.imminent_collision(1.0));  // full left would hit it: the one who remembers avoids
  EXPECT_FALSE(b.imminent_collision(1.0));
  EXPECT_FALSE(a.imminent_collision(0.0));
  const double t_now = v.state().time_s;
  while (v.next_observation(obs) && v.state().time_s < t_now + 3.5) {
    a.observe();
    v.send_command(0.0);
  }
  EXPECT_FALSE(a.knows(1));  // forgotten memory_s after it was last seen
  EXPECT_EQ(v.collision_count(), 0);
}

TEST(ExpertPilot, ReactionDelayDelaysTheResponse) {
  // the tree comes into the (short) view range 4 m ahead: a sudden appearance
  const auto first_response = [](double delay_s, double* command) {
    const sim::World world = test_world({tree(8.0, 0.0, 0.2), tree(8.2, 0.9, 0.2)});
    sim::SimVehicle v(world, fast());
    ExpertOptions o;
    o.view_range_m = 4.0;
    o.reaction_delay_s = delay_s;
    ExpertPilot expert(v, o);
    Observation obs;
    while (v.next_observation(obs) && obs.time_s < 5.0) {
      const double u = expert.decide({obs, {}, 0.0});
      if (std::abs(u) > 1e-9) {
        *command = u;
        return obs.time_s;
      }
      v.send_command(u);
    }
    return -1.0;
  };
  double u0 = 0.0, u1 = 0.0, u2 = 0.0;
  const double t0 = first_response(0.0, &u0);
  const double t1 = first_response(0.5, &u1);
  const double t2 = first_response(0.25, &u2);
  ASSERT_GT(t0, 0.0);
  EXPECT_NEAR(t1 - t0, 0.5, 1e-6);
  EXPECT_DOUBLE_EQ(u1, u0);  // the same answer, late
  // a fractional delay starts half a step earlier with half the answer (interpolation)
  EXPECT_NEAR(t2 - t0, 0.2, 1e-6);
  EXPECT_NEAR(u2, 0.5 * u0, 1e-9);
}

TEST(ExpertPilot, OvercorrectionScalesAndNoisePerturbsTheCommand) {
  const sim::World world = test_world({tree(5.0, 0.0, 0.2), tree(5.2, 0.9, 0.2)});
  sim::SimVehicle v(world, fast());
  ExpertOptions o;
  o.overcorrection_gain = 2.0;
  ExpertPilot expert(v, o);
  Observation obs;
  int strong = 0;
  for (int i = 0; i < 40 && v.next_observation(obs); ++i) {
    const double u = expert.decide({obs, {}, 0.0});
    const ExpertDecision& d = expert.last_decision();
    EXPECT_DOUBLE_EQ(u, clamp_command(2.0 * d.planned));
    strong += std::abs(d.planned) > 0.05 && std::abs(d.planned) < 0.5 ? 1 : 0;
    v.send_command(u);
  }
  EXPECT_GT(strong, 0);  // some commands were doubled without clipping

  // noise in the open: the plan is 0, the commands are the noise
  const sim::World open = test_world({});
  sim::SimVehicle w(open, fast());
  ExpertOptions n;
  n.noise_stddev = 0.2;
  n.seed = 9;
  ExpertPilot noisy(w, n);
  double sum = 0.0, sum2 = 0.0;
  const int count = 400;
  for (int i = 0; i < count && w.next_observation(obs); ++i) {
    const double u = noisy.decide({obs, {}, 0.0});
    sum += u;
    sum2 += u * u;
    w.send_command(0.0);
  }
  const double mean = sum / count, sd = std::sqrt(sum2 / count - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.04);
  EXPECT_NEAR(sd, 0.2, 0.03);
}

TEST(ExpertPilot, ImminentCollisionAheadNotOnAFreePath) {
  const sim::World world = test_world({tree(1.6, 0.0, 0.2), tree(6.0, 3.0, 0.2)});
  sim::SimVehicle v(world, fast());
  Observation obs;
  ASSERT_TRUE(v.next_observation(obs));
  for (const auto k : {ExpertKnowledge::visible, ExpertKnowledge::full_map}) {
    ExpertPilot expert(v, with_knowledge(k));
    EXPECT_TRUE(expert.imminent_collision(0.0)) << to_string(k);   // 1.6 m ahead, 1 s look-ahead
    EXPECT_FALSE(expert.imminent_collision(1.0)) << to_string(k);  // full left clears it
  }
  const sim::World far = test_world({tree(3.5, 0.0, 0.2)});
  sim::SimVehicle w(far, fast());
  ASSERT_TRUE(w.next_observation(obs));
  ExpertPilot expert(w);
  EXPECT_FALSE(expert.imminent_collision(0.0));  // beyond the 1 s look-ahead (1.5 m)
  ExpertOptions longer;
  longer.takeover_lookahead_s = 2.5;
  ExpertPilot cautious(w, longer);
  EXPECT_TRUE(cautious.imminent_collision(0.0));
}

TEST(ExpertPilot, SameSeedSameCommands) {
  const auto run = [](std::uint64_t seed) {
    const sim::World world = sim::World::from_preset("dense", 2);
    sim::SimVehicle v(world, fast());
    ExpertOptions o;
    o.noise_stddev = 0.1;
    o.reaction_delay_s = 0.2;
    o.seed = seed;
    ExpertPilot expert(v, o);
    return fly(v, expert, 300).commands;
  };
  const auto a = run(1), b = run(1), c = run(2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(ExpertPilot, IdBuffersHideOccludedTrees) {
  // a thin tree right behind a wide one: the geometric test sees both, the id buffer only one
  const sim::World world = test_world({tree(4.0, 0.0, 0.4), tree(8.0, 0.0, 0.05)});
  sim::SimOptions so;
  so.render_ids = true;
  sim::SimVehicle v(world, so);
  sim::SimVehicle g(world, fast());
  Observation obs;
  ASSERT_TRUE(v.next_observation(obs));
  ASSERT_TRUE(g.next_observation(obs));
  ASSERT_FALSE(v.ids().empty());
  ExpertPilot by_ids(v), by_geometry(g);
  by_ids.observe();
  by_geometry.observe();
  EXPECT_TRUE(by_ids.knows(1));
  EXPECT_FALSE(by_ids.knows(2));
  EXPECT_TRUE(by_geometry.knows(1));
  EXPECT_TRUE(by_geometry.knows(2));
}

}  // namespace
}  // namespace forestpilot
