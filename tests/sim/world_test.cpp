// Tests src/forestpilot/sim/world.cpp.
#include "forestpilot/sim/world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot::sim {
namespace {

// Expected density of one kind from the world's populations (/m^2).
double expected(const WorldParams& p, ObstacleKind kind, int thin = -1) {
  double d = 0.0;
  for (const auto& q : p.populations) {
    if (q.kind != kind) continue;
    if (thin == 1 && q.radius_min_m >= kThinTreeRadius_m) continue;
    if (thin == 0 && q.radius_max_m < kThinTreeRadius_m) continue;
    d += q.density_per_m2;
  }
  return d;
}

class PresetDensity : public ::testing::TestWithParam<std::pair<const char*, double>> {};

TEST_P(PresetDensity, MeasuredDensityPerKindWithinFivePercent) {
  const auto [name, trees_per_m2] = GetParam();
  const World w = World::from_preset(name, 11);
  // an area holding about 40000 trees
  const double half = 0.5 * std::sqrt(40000.0 / trees_per_m2);
  const WorldStats st = w.measure(half);
  // the spec's trees per square metre
  EXPECT_NEAR(st.per_m2[0], trees_per_m2, 0.05 * trees_per_m2) << name;
  for (int k = 0; k < kObstacleKindCount; ++k) {
    const double e = expected(w.params(), static_cast<ObstacleKind>(k));
    if (e <= 0.0) {
      EXPECT_EQ(st.per_m2[k], 0.0);
      continue;
    }
    // a kind with few instances gets the Poisson allowance of 4 standard deviations
    const double n = e * st.area_m2;
    const double tol = std::max(0.05, 4.0 / std::sqrt(n));
    EXPECT_NEAR(st.per_m2[k] / e, 1.0, tol)
        << name << " " << to_string(static_cast<ObstacleKind>(k));
  }
  EXPECT_NEAR(st.thin_trees_per_m2 / expected(w.params(), ObstacleKind::tree, 1), 1.0, 0.05);
  EXPECT_NEAR(st.large_trees_per_m2 / expected(w.params(), ObstacleKind::tree, 0), 1.0, 0.05);
  EXPECT_GT(st.mean_trunk_radius_m, 0.05);
}

INSTANTIATE_TEST_SUITE_P(Presets, PresetDensity,
                         ::testing::Values(std::make_pair("park", 1.0 / 144.0),
                                           std::make_pair("park-test", 1.0 / 100.0),
                                           std::make_pair("dense", 1.0 / 9.0)));

TEST(Presets, SpeedsAndCamerasOfThePaper) {
  const World arena = World::from_preset("arena", 1), park = World::from_preset("park", 1),
              dense = World::from_preset("dense", 1);
  EXPECT_DOUBLE_EQ(arena.params().vehicle.forward_speed_mps, 0.35);
  EXPECT_DOUBLE_EQ(park.params().vehicle.forward_speed_mps, 1.0);
  EXPECT_DOUBLE_EQ(dense.params().vehicle.forward_speed_mps, 1.5);
  EXPECT_EQ(park.params().camera.width, 320);
  EXPECT_EQ(park.params().camera.height, 240);
  EXPECT_DOUBLE_EQ(park.params().camera.hfov_deg, 93.0);
  EXPECT_EQ(dense.params().camera.width, 640);
  EXPECT_EQ(dense.params().camera.height, 360);
  EXPECT_DOUBLE_EQ(dense.params().camera.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(park.params().vehicle.latency_s, 0.1);
  EXPECT_DOUBLE_EQ(park.params().control_rate_hz, 10.0);
}

TEST(Presets, ArenaHasElevenScenariosWithTheirGoal) {
  const World w = World::from_preset("arena", 2);
  ASSERT_EQ(w.scenario_count(), 11);
  int by_count[3] = {0, 0, 0};
  for (int i = 0; i < w.scenario_count(); ++i) {
    const Scenario& s = w.scenario(i);
    ASSERT_LE(s.obstacles.size(), 2u);
    ++by_count[s.obstacles.size()];
    const double goal = std::hypot(s.goal_x_m - s.start_x_m, s.goal_y_m - s.start_y_m);
    EXPECT_GT(goal, 3.0);
    for (const auto& o : s.obstacles) {
      EXPECT_NE(o.id, 0);
      // between start and goal, near the straight path
      EXPECT_GT(o.x_m, s.start_x_m + 1.0);
      EXPECT_LT(o.x_m, s.goal_x_m - 1.0);
      EXPECT_LT(std::abs(o.y_m), 1.0);
    }
  }
  EXPECT_EQ(by_count[0], 1);
  EXPECT_EQ(by_count[1], 3);
  EXPECT_EQ(by_count[2], 7);
  EXPECT_THROW(w.scenario(11), Error);
}

TEST(Tiles, SameSeedSameForestOtherSeedOther) {
  const World a = World::from_preset("dense", 5), b = World::from_preset("dense", 5),
              c = World::from_preset("dense", 6);
  std::vector<Obstacle> ta, tb, tc;
  a.tile_obstacles(3, -2, ta);
  b.tile_obstacles(3, -2, tb);
  c.tile_obstacles(3, -2, tc);
  ASSERT_EQ(ta.size(), tb.size());
  for (std::size_t i = 0; i < ta.size(); ++i) {
    EXPECT_EQ(ta[i].id, tb[i].id);
    EXPECT_EQ(ta[i].x_m, tb[i].x_m);
    EXPECT_EQ(ta[i].radius_m, tb[i].radius_m);
  }
  ASSERT_FALSE(tc.empty());
  EXPECT_NE(ta.front().x_m, tc.front().x_m);
}

TEST(Tiles, IdsAreNonZeroAndUniqueAlongTenKilometres) {
  const World w = World::from_preset("dense", 9);
  std::set<std::int32_t> ids;
  std::size_t n = 0;
  std::vector<Obstacle> tile;
  const auto tiles_x = static_cast<std::int64_t>(10000.0 / w.params().tile_size_m);
  for (std::int64_t tx = 0; tx <= tiles_x; ++tx) {
    for (std::int64_t ty = -1; ty <= 1; ++ty) {
      w.tile_obstacles(tx, ty, tile);
      for (const auto& o : tile) {
        EXPECT_NE(o.id, 0);
        ids.insert(o.id);
        ++n;
      }
    }
  }
  EXPECT_EQ(ids.size(), n);
  EXPECT_GT(n, 100000u);
}

TEST(Tiles, ObstaclesInReturnsExactlyThoseTouchingTheRectangle) {
  const World w = World::from_preset("dense", 4);
  const Rect r{13.0, 41.0, -7.5, 6.0};
  std::vector<Obstacle> got;
  w.obstacles_in(r, got);
  // brute force over a generous block of tiles
  std::set<std::int32_t> want;
  std::vector<Obstacle> tile;
  for (std::int64_t tx = -2; tx <= 4; ++tx)
    for (std::int64_t ty = -3; ty <= 2; ++ty) {
      w.tile_obstacles(tx, ty, tile);
      for (const auto& o : tile)
        if (o.footprint().intersects(r)) want.insert(o.id);
    }
  std::set<std::int32_t> got_ids;
  for (const auto& o : got) got_ids.insert(o.id);
  EXPECT_EQ(got_ids, want);
  EXPECT_GT(want.size(), 50u);
}

TEST(Tiles, BranchesHangOnTreesAtFlightHeight) {
  const World w = World::from_preset("dense", 4);
  std::vector<Obstacle> tile;
  w.tile_obstacles(1, 1, tile);
  int branches = 0;
  for (const auto& b : tile) {
    if (b.kind != ObstacleKind::branch) continue;
    ++branches;
    bool on_tree = false;
    for (const auto& t : tile)
      if (t.kind == ObstacleKind::tree &&
          std::hypot(t.x_m - b.x0_m, t.y_m - b.y0_m) <= t.radius_m + 1e-9)
        on_tree = true;
    EXPECT_TRUE(on_tree);
    EXPECT_GT(b.z_max_m, 0.3);
    EXPECT_LT(b.z_min_m, 4.0);
  }
  EXPECT_GT(branches, 0);
}

TEST(Tiles, StartIsClear) {
  const World w = World::from_preset("dense", 8);
  std::vector<Obstacle> near;
  w.obstacles_in({-3, 3, -3, 3}, near);
  for (const auto& o : near) EXPECT_GE(footprint_clearance(o, 0.0, 0.0), w.params().clear_radius_m);
}

// ---- bad input ----

std::string error_of(const std::string& yaml) {
  try {
    World::from_yaml_string(yaml, 1, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(WorldFile, UnknownPresetNamesTheValidOnes) {
  try {
    World::from_preset("jungle", 1);
    FAIL();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("jungle"), std::string::npos);
    EXPECT_NE(m.find("park-test"), std::string::npos);
  }
  EXPECT_NE(error_of("base: jungle\n").find("base"), std::string::npos);
}

TEST(WorldFile, InvalidYamlGivesTheLine) {
  const std::string m = error_of("name: x\ncamera: {width: 3\n");
  EXPECT_NE(m.find("invalid YAML"), std::string::npos) << m;
  EXPECT_NE(m.find("test.yaml"), std::string::npos) << m;
}

TEST(WorldFile, NegativeDensityNamesTheField) {
  const std::string m = error_of(
      "forest:\n  populations:\n    - {kind: tree, density_per_m2: 0.1}\n"
      "    - {kind: bush, density_per_m2: -0.01}\n");
  EXPECT_NE(m.find("forest.populations[1].density_per_m2"), std::string::npos) << m;
}

TEST(WorldFile, NegativeRadiusNamesTheField) {
  EXPECT_NE(error_of("obstacles:\n  - {kind: tree, x_m: 3, y_m: 0, radius_m: -0.2}\n")
                .find("obstacles[0].radius_m"),
            std::string::npos);
  EXPECT_NE(error_of("forest:\n  populations:\n    - {kind: tree, density_per_m2: 0.1, "
                     "radius_m: [-0.1, 0.2]}\n")
                .find("forest.populations[0].radius_m"),
            std::string::npos);
}

TEST(WorldFile, UnknownKindAndUnknownFieldAreNamed) {
  const std::string m = error_of("obstacles:\n  - {kind: tree, x_m: 3}\n  - {kind: cactus}\n");
  EXPECT_NE(m.find("obstacles[1].kind"), std::string::npos) << m;
  EXPECT_NE(m.find("cactus"), std::string::npos) << m;
  EXPECT_NE(error_of("camera: {fov: 90}\n").find("camera.fov"), std::string::npos);
  EXPECT_NE(error_of("camera: {hfov_deg: abc}\n").find("camera.hfov_deg"), std::string::npos);
}

TEST(WorldFile, ParsesEveryField) {
  const World w = World::from_yaml_string(R"(
name: test-world
base: dense
flight: {speed_mps: 2.0, altitude_m: 1.7}
camera: {width: 160, height: 120, hfov_deg: 80, rate_hz: 20}
control: {rate_hz: 5}
vehicle: {latency_s: 0.2, body_radius_m: 0.3}
forest:
  tile_size_m: 25
  populations:
    - {kind: tree, density_per_m2: 0.02, radius_m: [0.2, 0.3], height_m: [8, 9]}
obstacles:
  - {kind: tree, x_m: 5, y_m: 1, radius_m: 0.3, height_m: 10}
  - {kind: branch, from: [4, -1, 1.5], to: [4, 1, 1.6], radius_m: 0.03}
  - {kind: rock, x_m: 8, y_m: 0, radius_m: 0.5, half_height_m: 0.3}
  - {kind: sign, x_m: 9, y_m: 2}
scenarios:
  - {name: s0, start: [0, 0], goal: [10, 0], obstacles: [{kind: pole, x_m: 5, y_m: 0}]}
)",
                                          3);
  const WorldParams& p = w.params();
  EXPECT_EQ(p.name, "test-world");
  EXPECT_DOUBLE_EQ(p.vehicle.forward_speed_mps, 2.0);
  EXPECT_DOUBLE_EQ(p.vehicle.altitude_m, 1.7);
  EXPECT_EQ(p.camera.width, 160);
  EXPECT_DOUBLE_EQ(p.camera.hfov_deg, 80.0);
  EXPECT_DOUBLE_EQ(p.control_rate_hz, 5.0);
  EXPECT_DOUBLE_EQ(p.vehicle.latency_s, 0.2);
  EXPECT_DOUBLE_EQ(p.tile_size_m, 25.0);
  ASSERT_EQ(p.populations.size(), 1u);
  ASSERT_EQ(w.explicit_obstacles().size(), 4u);
  EXPECT_EQ(w.explicit_obstacles()[1].kind, ObstacleKind::branch);
  EXPECT_DOUBLE_EQ(w.explicit_obstacles()[1].z1_m, 1.6);
  ASSERT_EQ(w.scenario_count(), 1);
  EXPECT_EQ(w.scenario(0).obstacles.at(0).kind, ObstacleKind::pole);
  EXPECT_NE(w.scenario(0).obstacles.at(0).id, w.explicit_obstacles()[0].id);
}

TEST(WorldFile, ShippedExampleWorldsLoad) {
  for (const char* f : {"/worlds/example-forest.yaml", "/worlds/slalom.yaml"}) {
    const std::string path = std::string(FORESTPILOT_SOURCE_DIR) + f;
    EXPECT_NO_THROW(World::from_yaml_file(path, 1)) << path;
  }
  EXPECT_THROW(World::from_yaml_file("/nonexistent/world.yaml", 1), Error);
}

// The unseen forests (docs/worlds.md): a policy trained in dense flies them unchanged (dense's
// camera, flight, control and vehicle), and each differs from dense in its stated way.
TEST(WorldFile, UnseenForestsKeepDenseCameraAndFlightAndDifferInTheirWay) {
  const auto load = [](const char* name) {
    return World::from_yaml_file(std::string(FORESTPILOT_SOURCE_DIR) + "/worlds/" + name, 1);
  };
  const World dense = World::from_preset("dense", 1);
  const WorldParams& d = dense.params();
  const auto trees = [](const WorldParams& p, bool thin) {
    double sum = 0.0;
    for (const auto& q : p.populations)
      if (q.kind == ObstacleKind::tree && (q.radius_max_m < kThinTreeRadius_m) == thin)
        sum += q.density_per_m2;
    return sum;
  };
  const auto density = [](const WorldParams& p, ObstacleKind kind) {
    double sum = 0.0;
    for (const auto& q : p.populations)
      if (q.kind == kind) sum += q.density_per_m2;
    return sum;
  };
  const World birches = load("unseen-birches.yaml");
  const World old_growth = load("unseen-old-growth.yaml");
  const World noisy = load("unseen-noisy-camera.yaml");
  for (const World* w : {&birches, &old_growth, &noisy}) {
    const WorldParams& p = w->params();
    SCOPED_TRACE(p.name);
    EXPECT_EQ(p.camera.width, d.camera.width);
    EXPECT_EQ(p.camera.height, d.camera.height);
    EXPECT_DOUBLE_EQ(p.camera.hfov_deg, d.camera.hfov_deg);
    EXPECT_DOUBLE_EQ(p.camera.rate_hz, d.camera.rate_hz);
    EXPECT_EQ(p.camera.views, d.camera.views);
    EXPECT_TRUE(same_camera(p.camera.spec(), d.camera.spec()));
    EXPECT_DOUBLE_EQ(p.vehicle.forward_speed_mps, d.vehicle.forward_speed_mps);
    EXPECT_DOUBLE_EQ(p.vehicle.altitude_m, d.vehicle.altitude_m);
    EXPECT_DOUBLE_EQ(p.vehicle.max_lateral_speed_mps, d.vehicle.max_lateral_speed_mps);
    EXPECT_DOUBLE_EQ(p.vehicle.max_lateral_accel_mps2, d.vehicle.max_lateral_accel_mps2);
    EXPECT_DOUBLE_EQ(p.vehicle.latency_s, d.vehicle.latency_s);
    EXPECT_DOUBLE_EQ(p.vehicle.body_radius_m, d.vehicle.body_radius_m);
    EXPECT_DOUBLE_EQ(p.control_rate_hz, d.control_rate_hz);
    EXPECT_FALSE(p.arena);
  }
  // birches: many thin trunks of 0.02-0.06 m, fewer large trees, park colours, bright, open
  const WorldParams& b = birches.params();
  for (const auto& q : b.populations)
    if (q.kind == ObstacleKind::tree && q.radius_max_m < kThinTreeRadius_m) {
      EXPECT_DOUBLE_EQ(q.radius_min_m, 0.02);
      EXPECT_DOUBLE_EQ(q.radius_max_m, 0.06);
    }
  EXPECT_GT(trees(b, true), 2.0 * trees(d, true));
  EXPECT_LT(trees(b, false), 0.5 * trees(d, false));
  EXPECT_FLOAT_EQ(b.appearance.ground_a[1], make_appearance("park", 1).ground_a[1]);
  EXPECT_GT(b.appearance.ambient, 0.55);  // dense: 0.35-0.55
  EXPECT_LT(b.appearance.canopy_coverage, 0.55);
  // old growth: fewer, thick (0.3-0.6 m) trunks, more branches and leaves, dark, hazy, closed
  const WorldParams& o = old_growth.params();
  for (const auto& q : o.populations)
    if (q.kind == ObstacleKind::tree && q.radius_max_m >= kThinTreeRadius_m) {
      EXPECT_DOUBLE_EQ(q.radius_min_m, 0.3);
      EXPECT_DOUBLE_EQ(q.radius_max_m, 0.6);
    }
  EXPECT_LT(trees(o, false), 0.5 * trees(d, false));
  EXPECT_GT(density(o, ObstacleKind::branch), density(d, ObstacleKind::branch));
  EXPECT_GT(density(o, ObstacleKind::foliage), density(d, ObstacleKind::foliage));
  EXPECT_LT(o.appearance.ambient, 0.35);
  EXPECT_LT(o.appearance.haze_distance_m, 28.0);  // dense: 28-45 m
  EXPECT_GT(o.appearance.canopy_coverage, 0.85);
  // noisy camera: dense's mix on other tiles, park colours, strong noise and JPEG artifacts
  const WorldParams& n = noisy.params();
  EXPECT_DOUBLE_EQ(n.camera.noise_stddev, 8.0);
  EXPECT_DOUBLE_EQ(d.camera.noise_stddev, 2.5);
  EXPECT_EQ(n.camera.jpeg_quality, 40);
  EXPECT_EQ(d.camera.jpeg_quality, 0);
  EXPECT_NE(n.tile_size_m, d.tile_size_m);
  EXPECT_NEAR(trees(n, false) + trees(n, true), trees(d, false) + trees(d, true), 0.01);
  EXPECT_FLOAT_EQ(n.appearance.ground_a[1], make_appearance("park", 1).ground_a[1]);
}

}  // namespace
}  // namespace forestpilot::sim
