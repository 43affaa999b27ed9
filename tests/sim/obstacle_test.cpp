// Tests src/forestpilot/sim/obstacle.cpp.
#include "forestpilot/sim/obstacle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "forestpilot/core/error.hpp"

namespace forestpilot::sim {
namespace {

Obstacle trunk(double x, double y, double r, double h) {
  Obstacle o;
  o.kind = ObstacleKind::tree;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_min_m = 0.0;
  o.z_max_m = h;
  return o;
}

TEST(ObstacleKind, RoundTripsEveryName) {
  for (int k = 0; k < kObstacleKindCount; ++k) {
    const auto kind = static_cast<ObstacleKind>(k);
    EXPECT_EQ(parse_obstacle_kind(to_string(kind)), kind);
  }
}

TEST(ObstacleKind, UnknownNameIsAnErrorNamingTheField) {
  try {
    parse_obstacle_kind("cactus", "obstacles[3].kind");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("obstacles[3].kind"), std::string::npos) << m;
    EXPECT_NE(m.find("cactus"), std::string::npos) << m;
  }
}

TEST(Clearance, CylinderIsDistanceToSurfaceWithinItsHeight) {
  const Obstacle o = trunk(2.0, 1.0, 0.3, 5.0);
  EXPECT_NEAR(clearance(o, 2.0, 3.0, 1.5), 2.0 - 0.3, 1e-12);
  EXPECT_NEAR(clearance(o, 2.1, 1.0, 1.5), -0.2, 1e-12);  // inside
  EXPECT_TRUE(std::isinf(clearance(o, 2.0, 3.0, 6.0)));   // above the top
  EXPECT_TRUE(o.footprint().intersects({2.25, 3.0, 0.0, 1.0}));
  EXPECT_FALSE(o.footprint().intersects({2.35, 3.0, 0.0, 1.0}));
}

TEST(Clearance, ThinTreeThreshold) {
  EXPECT_TRUE(trunk(0, 0, 0.099, 5).is_thin_tree());
  EXPECT_FALSE(trunk(0, 0, 0.10, 5).is_thin_tree());
}

TEST(Clearance, EllipsoidCrossSectionShrinksAwayFromItsCentre) {
  Obstacle o;
  o.kind = ObstacleKind::foliage;
  o.x_m = 0.0;
  o.y_m = 0.0;
  o.radius_m = 1.0;
  o.z_min_m = 1.0;
  o.z_max_m = 2.0;  // centre 1.5, vertical half extent 0.5
  EXPECT_NEAR(clearance(o, 3.0, 0.0, 1.5), 2.0, 1e-12);
  // at z = 1.75 the cut radius is sqrt(1 - 0.5^2) = 0.866
  EXPECT_NEAR(clearance(o, 3.0, 0.0, 1.75), 3.0 - std::sqrt(0.75), 1e-12);
  EXPECT_TRUE(std::isinf(clearance(o, 3.0, 0.0, 2.1)));
}

TEST(Clearance, HorizontalBranchAtItsHeightOnly) {
  Obstacle o;
  o.kind = ObstacleKind::branch;
  o.x0_m = 5.0;
  o.y0_m = -1.0;
  o.x1_m = 5.0;
  o.y1_m = 1.0;
  o.z0_m = o.z1_m = 1.5;
  o.radius_m = 0.03;
  EXPECT_NEAR(clearance(o, 4.0, 0.5, 1.5), 1.0 - 0.03, 1e-12);
  EXPECT_NEAR(clearance(o, 5.0, 2.0, 1.5), 1.0 - 0.03, 1e-12);  // beyond the tip
  EXPECT_TRUE(std::isinf(clearance(o, 4.0, 0.5, 1.6)));
  EXPECT_NEAR(footprint_clearance(o, 4.0, 0.5), 0.97, 1e-12);
}

TEST(Clearance, SlantedBranchCrossesTheAltitudeAtOnePoint) {
  Obstacle o;
  o.kind = ObstacleKind::branch;
  o.x0_m = 0.0;
  o.y0_m = 0.0;
  o.z0_m = 1.0;
  o.x1_m = 2.0;
  o.y1_m = 0.0;
  o.z1_m = 3.0;  // 45 degrees up: at z = 2 the axis is at x = 1
  o.radius_m = 0.05;
  EXPECT_LT(clearance(o, 1.0, 0.0, 2.0), 0.0);
  EXPECT_NEAR(clearance(o, 1.0, 1.0, 2.0), 1.0 - 0.05, 1e-9);
  // the part at other altitudes is far in x
  EXPECT_GT(clearance(o, 0.0, 0.0, 2.0), 0.9);
}

TEST(Clearance, SignBoardAndPost) {
  Obstacle o;
  o.kind = ObstacleKind::sign;
  o.x_m = 0.0;
  o.y_m = 0.0;
  o.x0_m = 0.0;
  o.y0_m = -0.5;
  o.x1_m = 0.0;
  o.y1_m = 0.5;
  o.radius_m = 0.02;
  o.z_min_m = 1.4;
  o.z_max_m = 2.0;
  EXPECT_NEAR(clearance(o, 1.0, 0.4, 1.7), 0.98, 1e-12);                     // board
  EXPECT_NEAR(clearance(o, 1.0, 0.0, 1.0), 1.0 - kSignPostRadius_m, 1e-12);  // post
  EXPECT_TRUE(std::isinf(clearance(o, 1.0, 0.0, 2.5)));
}

}  // namespace
}  // namespace forestpilot::sim
