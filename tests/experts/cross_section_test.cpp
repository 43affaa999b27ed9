// Tests src/forestpilot/experts/cross_section.cpp.
#include "forestpilot/experts/cross_section.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "forestpilot/core/rng.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot::experts {
namespace {

TEST(CrossSection, MatchesSimClearanceOnTheDenseMix) {
  const sim::World world = sim::World::from_preset("dense", 5);
  std::vector<sim::Obstacle> list;
  world.obstacles_in({0.0, 40.0, -20.0, 20.0}, list);
  Rng rng(1, "cross-section-test");
  int with_section = 0, branches = 0;
  for (const auto& o : list) {
    Capsule c;
    const bool has = cross_section(o, 1.5, &c);
    for (int i = 0; i < 20; ++i) {
      const double x = o.x_m + rng.uniform(-3.0, 3.0), y = o.y_m + rng.uniform(-3.0, 3.0);
      const double exact = sim::clearance(o, x, y, 1.5);
      if (!has) {
        EXPECT_TRUE(std::isinf(exact)) << sim::to_string(o.kind);
        continue;
      }
      const double mine = capsule_clearance(c, x, y);
      if (o.kind == sim::ObstacleKind::branch) {
        // conservative by at most the branch radius
        EXPECT_LE(mine, exact + 1e-9);
        EXPECT_GE(mine, exact - o.radius_m - 1e-9);
      } else {
        EXPECT_NEAR(mine, exact, 1e-9) << sim::to_string(o.kind);
      }
    }
    with_section += has ? 1 : 0;
    branches += has && o.kind == sim::ObstacleKind::branch ? 1 : 0;
  }
  EXPECT_GT(with_section, 50);  // the sample covered many obstacles and some branches
  EXPECT_GT(branches, 0);
}

TEST(CrossSection, NoneAboveATreeOrBelowAFoliageBlob) {
  sim::Obstacle t;
  t.kind = sim::ObstacleKind::tree;
  t.radius_m = 0.2;
  t.z_max_m = 1.0;  // a tree lower than the flight altitude
  Capsule c;
  EXPECT_FALSE(cross_section(t, 1.5, &c));
  EXPECT_TRUE(cross_section(t, 0.5, &c));
  sim::Obstacle f;
  f.kind = sim::ObstacleKind::foliage;
  f.radius_m = 0.5;
  f.z_min_m = 2.0;
  f.z_max_m = 3.0;
  EXPECT_FALSE(cross_section(f, 1.5, &c));
  ASSERT_TRUE(cross_section(f, 2.5, &c));
  EXPECT_NEAR(c.radius_m, 0.5, 1e-12);  // the widest cut at the centre
}

TEST(CrossSection, InViewFollowsTheFieldOfViewAndRange) {
  const Capsule ahead{5.0, 0.0, 5.0, 0.0, 0.2, 1};
  EXPECT_TRUE(in_view(ahead, 0.0, 0.0, 0.0, 90.0, 15.0));
  EXPECT_FALSE(in_view(ahead, 0.0, 0.0, 3.14159265, 90.0, 15.0));  // behind
  EXPECT_FALSE(in_view(ahead, 0.0, 0.0, 0.0, 90.0, 4.0));          // beyond range
  // centre at 50 deg, half-width asin(0.2 / |c|) ~ 5.5 deg: its edge is inside a 93 deg view
  const double a = 50.0 * 3.14159265 / 180.0;
  const Capsule side{
      2.0 * std::cos(a), 2.0 * std::sin(a), 2.0 * std::cos(a), 2.0 * std::sin(a), 0.2, 2};
  EXPECT_TRUE(in_view(side, 0.0, 0.0, 0.0, 93.0, 15.0));
  EXPECT_FALSE(in_view(side, 0.0, 0.0, 0.0, 80.0, 15.0));
  // a long segment seen only by its far end
  const Capsule branch{-1.0, 1.0, 3.0, 1.0, 0.02, 3};
  EXPECT_TRUE(in_view(branch, 0.0, 0.0, 0.0, 60.0, 15.0));
  EXPECT_FALSE(in_view(branch, 0.0, 0.0, 0.0, 30.0, 15.0));
}

}  // namespace
}  // namespace forestpilot::experts
