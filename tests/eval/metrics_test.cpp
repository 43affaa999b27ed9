// Tests src/forestpilot/eval/metrics.cpp on hand-built flights with known answers.
#include "forestpilot/eval/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

using sim::ObstacleKind;

SeenObstacle tree(std::int32_t id, int pixels, double distance_m, bool left = false,
                  bool right = false, bool thin = false) {
  SeenObstacle s;
  s.id = id;
  s.kind = ObstacleKind::tree;
  s.thin_tree = thin;
  s.pixels = pixels;
  s.at_left_edge = left;
  s.at_right_edge = right;
  s.distance_m = distance_m;
  return s;
}

FrameFacts frame(double t, double u, std::vector<SeenObstacle> seen = {},
                 std::vector<Impact> impacts = {}) {
  FrameFacts f;
  f.time_s = t;
  f.command = u;
  f.seen = std::move(seen);
  f.impacts = std::move(impacts);
  return f;
}

TEST(Metrics, TwoCollisionsOver100Metres) {
  FlightMetrics m;
  // a large tree seen for a second, then hit; a thin tree seen, then hit
  for (int i = 0; i < 10; ++i) m.add(frame(0.1 * i, 0.0, {tree(7, 500, 5.0 - 0.4 * i)}));
  m.add(frame(1.0, 0.0, {}, {{7, ObstacleKind::tree, false}}));
  for (int i = 11; i < 20; ++i) m.add(frame(0.1 * i, 0.0, {tree(9, 80, 3.0, false, false, true)}));
  m.add(frame(2.0, 0.0, {}, {{9, ObstacleKind::tree, true}}));
  const auto t = m.finish(100.0);
  EXPECT_EQ(t.failure_count(), 2);
  EXPECT_EQ(t.failures[static_cast<int>(FailureType::large_tree)], 1);
  EXPECT_EQ(t.failures[static_cast<int>(FailureType::thin_tree)], 1);
  EXPECT_DOUBLE_EQ(t.distance_per_failure(), 50.0);
  EXPECT_DOUBLE_EQ(t.distance_per_failure_excluding_fov_and_foliage(), 50.0);
}

TEST(Metrics, ACollisionWithAnObstacleNeverSeenIsTooNarrowFov) {
  FlightMetrics m;
  for (int i = 0; i < 10; ++i) m.add(frame(0.1 * i, 0.0, {tree(3, 400, 6.0)}));
  m.add(frame(1.0, 0.0, {}, {{4, ObstacleKind::tree, false}}));  // id 4 never in a frame
  // seen, but only 1.5 s before the impact: also outside the 1 s window
  m.add(frame(1.1, 0.0, {tree(5, 300, 2.0)}));
  for (int i = 12; i < 27; ++i) m.add(frame(0.1 * i, 0.0));
  m.add(frame(2.7, 0.0, {}, {{5, ObstacleKind::tree, false}}));
  // seen with too few pixels: not visible
  m.add(frame(2.8, 0.0, {tree(6, kVisiblePixels - 1, 1.0)}));
  m.add(frame(2.9, 0.0, {}, {{6, ObstacleKind::branch, false}}));
  const auto t = m.finish(30.0);
  EXPECT_EQ(t.failures[static_cast<int>(FailureType::too_narrow_fov)], 3);
  EXPECT_EQ(t.failure_count_excluding_fov_and_foliage(), 0);
  EXPECT_TRUE(std::isinf(t.distance_per_failure_excluding_fov_and_foliage()));
}

TEST(Metrics, BranchesAndFoliageAreLeavesAndBranchesWhenSeen) {
  FlightMetrics m;
  SeenObstacle b = tree(11, 200, 2.0);
  b.kind = ObstacleKind::branch;
  m.add(frame(0.0, 0.0, {b}));
  m.add(frame(0.1, 0.0, {}, {{11, ObstacleKind::branch, false}}));
  const auto t = m.finish(10.0);
  EXPECT_EQ(t.failures[static_cast<int>(FailureType::leaves_and_branches)], 1);
  EXPECT_EQ(t.failure_count_excluding_fov_and_foliage(), 0);
}

TEST(Metrics, ATreeLeavingTheImageEdgeNearbyIsPassed) {
  FlightMetrics m;
  // tree 1 drifts to the left edge within 10 m and leaves: passed, with a strong command in its
  // last 2 s of visibility: actively avoided
  for (int i = 0; i < 30; ++i)
    m.add(frame(0.1 * i, i >= 25 ? -0.6 : 0.1, {tree(1, 300, 9.0 - 0.2 * i, i >= 28)}));
  // tree 2 leaves through the right edge but 15 m away: not passed
  for (int i = 30; i < 40; ++i) m.add(frame(0.1 * i, 0.1, {tree(2, 300, 15.0, false, i >= 38)}));
  // tree 3 vanishes in the middle of the image (occluded): not passed
  for (int i = 40; i < 50; ++i) m.add(frame(0.1 * i, 0.1, {tree(3, 300, 5.0)}));
  // tree 4 passes on the right with weak commands only: passive
  for (int i = 50; i < 80; ++i) m.add(frame(0.1 * i, 0.2, {tree(4, 300, 4.0, false, i >= 78)}));
  m.add(frame(8.0, 0.0));
  const auto t = m.finish(12.0);
  EXPECT_EQ(t.trees_passed, 2);
  EXPECT_EQ(t.actively_avoided, 1);
  EXPECT_DOUBLE_EQ(t.active_share(), 0.5);
  EXPECT_DOUBLE_EQ(t.metres_per_tree_passed(), 6.0);
}

TEST(Metrics, AStrongCommandOutsideTheLastTwoSecondsIsNotActive) {
  FlightMetrics m;
  for (int i = 0; i < 50; ++i)
    m.add(frame(0.1 * i, i < 10 ? 0.9 : 0.0, {tree(1, 300, 5.0, i >= 48)}));
  m.add(frame(5.0, 0.0));
  const auto t = m.finish(5.0);
  EXPECT_EQ(t.trees_passed, 1);
  EXPECT_EQ(t.actively_avoided, 0);
  EXPECT_EQ(t.strong_steps, 10);
}

TEST(Metrics, TotalsAddUpAndInterventionsCountFlights) {
  FlightMetrics a, b;
  FrameFacts f = frame(0.0, 0.0);
  f.intervention = true;
  a.add(f);
  b.add(frame(0.0, 0.0));
  MetricsTotals t = a.finish(10.0);
  t += b.finish(30.0);
  EXPECT_EQ(t.flights, 2);
  EXPECT_DOUBLE_EQ(t.distance_m, 40.0);
  EXPECT_DOUBLE_EQ(t.intervention_share(), 0.5);
}

// Totals are written and read by name, and a file without a field says which one is missing.
TEST(Metrics, TotalsRoundTripThroughJsonWithNamedFields) {
  MetricsTotals t;
  t.flights = 3;
  t.distance_m = 123.456789012345;
  t.failures = {1, 2, 3, 4, 5};
  t.trees_passed = 17;
  t.actively_avoided = 9;
  t.flights_with_intervention = 2;
  t.interventions = 31;
  t.steps = 4000;
  t.strong_steps = 1200;
  const nlohmann::json j = t;
  EXPECT_EQ(j.at("distance_m").get<double>(), t.distance_m);
  EXPECT_EQ(j.at("failures").at("thin tree").get<int>(), 2);
  EXPECT_EQ(j.at("failures").at("too narrow FOV").get<int>(), 5);
  EXPECT_EQ(j.at("strong_steps").get<std::int64_t>(), 1200);
  const auto back = nlohmann::json::parse(j.dump()).get<MetricsTotals>();
  EXPECT_EQ(back.flights, t.flights);
  EXPECT_EQ(back.distance_m, t.distance_m);  // bit for bit
  EXPECT_EQ(back.failures, t.failures);
  EXPECT_EQ(back.trees_passed, t.trees_passed);
  EXPECT_EQ(back.actively_avoided, t.actively_avoided);
  EXPECT_EQ(back.flights_with_intervention, t.flights_with_intervention);
  EXPECT_EQ(back.interventions, t.interventions);
  EXPECT_EQ(back.steps, t.steps);
  EXPECT_EQ(back.strong_steps, t.strong_steps);

  const auto error_of = [](const nlohmann::json& bad) -> std::string {
    try {
      (void)bad.get<MetricsTotals>();
    } catch (const Error& e) {
      return e.what();
    }
    return "no error";
  };
  nlohmann::json missing = j;
  missing.erase("steps");
  EXPECT_NE(error_of(missing).find("missing field \"steps\""), std::string::npos)
      << error_of(missing);
  nlohmann::json no_type = j;
  no_type["failures"].erase("large tree");
  EXPECT_NE(error_of(no_type).find("\"large tree\""), std::string::npos) << error_of(no_type);
  nlohmann::json text = j;
  text["flights"] = "three";
  EXPECT_NE(error_of(text).find("\"flights\" must be a number"), std::string::npos)
      << error_of(text);
  // the positional form is refused, not misread
  EXPECT_NE(error_of(nlohmann::json::array({3, 123.4, {1, 2, 3, 4, 5}})).find("named fields"),
            std::string::npos);
}

TEST(Metrics, FailureTypesAreReadBackFromTheirNames) {
  for (int t = 0; t < kFailureTypes; ++t) {
    const auto type = static_cast<FailureType>(t);
    EXPECT_EQ(failure_type_from_string(to_string(type)), type);
  }
  try {
    failure_type_from_string("big tree");
    FAIL() << "read an unknown failure type";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"big tree\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("\"large tree\""), std::string::npos) << e.what();
  }
}

// The exact Poisson interval, against chi-square quantiles from a statistics table:
// chi2(0.025; 20) = 9.591, chi2(0.975; 22) = 36.781, chi2(0.975; 2) = 7.378.
TEST(Metrics, DistancePerFailureHasItsPoissonInterval) {
  const DistancePerFailure d = distance_per_failure(360.0, 10);
  EXPECT_DOUBLE_EQ(d.value_m, 36.0);
  EXPECT_NEAR(d.low_m, 360.0 / (36.781 / 2), 0.01);  // 19.6
  EXPECT_NEAR(d.high_m, 360.0 / (9.591 / 2), 0.01);  // 75.1
  EXPECT_EQ(d.str(), "36.0 [19.6, 75.1]");
  const DistancePerFailure none = distance_per_failure(400.0, 0);
  EXPECT_TRUE(std::isinf(none.value_m));
  EXPECT_TRUE(std::isinf(none.high_m));
  EXPECT_NEAR(none.low_m, 400.0 / (7.378 / 2), 0.01);  // 108.4
  EXPECT_EQ(none.str(), "none in 400 m [>= 108.4]");
  // 1 failure in 100 m: chi2(0.975; 4) = 11.143; chi2(0.025; 2) / 2 = -ln(0.975) exactly
  const DistancePerFailure one = distance_per_failure(100.0, 1);
  EXPECT_NEAR(one.low_m, 100.0 / (11.143 / 2), 0.01);
  EXPECT_NEAR(one.high_m, 100.0 / -std::log(0.975), 1e-6);
}

TEST(Metrics, OverlappingIntervalsDoNotRank) {
  // 36.4 vs 18.2 m per failure over 400 m (the README's dense DAgger and cloning)
  const auto dagger = distance_per_failure(400.0, 11), cloning = distance_per_failure(400.0, 22);
  EXPECT_TRUE(dagger.overlaps(cloning));
  EXPECT_TRUE(cloning.overlaps(dagger));
  // 5 against 60 failures over 1 km do not overlap
  EXPECT_FALSE(distance_per_failure(1000.0, 5).overlaps(distance_per_failure(1000.0, 60)));
  MetricsTotals t;
  t.distance_m = 360.0;
  t.failures[0] = 10;
  EXPECT_NEAR(t.per_failure().high_m, 75.07, 0.01);
}

}  // namespace
}  // namespace forestpilot
