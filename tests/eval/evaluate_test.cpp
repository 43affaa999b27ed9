// Tests src/forestpilot/eval/evaluate.cpp: test lines, repeatability, baselines against the
// expert, and the JSON of a result.
#include "forestpilot/eval/evaluate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "../dagger/test_worlds.hpp"
#include "../support/thread_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/teachers.hpp"
#include "forestpilot/experts/expert_teacher.hpp"

namespace forestpilot {
namespace {

// The simulated expert that knows every obstacle of the world.
std::shared_ptr<const Teacher> full_map_expert() {
  ExpertOptions e;
  e.knowledge = ExpertKnowledge::full_map;
  return make_teacher("expert", e);
}

EvaluationOptions small_options(double distance_m, std::vector<std::uint64_t> seeds) {
  EvaluationOptions o;
  o.distance_m = distance_m;
  o.seeds = std::move(seeds);
  o.threads = 2;
  o.rollout.features = testing::small_features();
  return o;
}

TEST(Evaluate, TestLinesAreFarFromTrainingAndDistinctPerSeed) {
  const auto world = sim::World::from_yaml_string(testing::forest_yaml(0.1), 1);
  EvaluationOptions o = small_options(40.0, {1, 2, 3});
  o.flights_per_seed = 2;
  const auto specs = test_flights(world, o);
  ASSERT_EQ(specs.size(), 6u);
  std::set<double> lines;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    EXPECT_EQ(specs[i].flight_id, 500001 + static_cast<std::int64_t>(i));
    EXPECT_GE(specs[i].start_y_m, 20000.0);
    EXPECT_DOUBLE_EQ(specs[i].distance_m, 20.0);
    lines.insert(specs[i].start_y_m);
  }
  EXPECT_EQ(lines.size(), 6u);
  o.seeds = {};
  EXPECT_EQ(o.is_valid().message(), "seeds must not be empty");
  o = small_options(40.0, {1});
  o.rollout.render_ids = false;
  EXPECT_EQ(o.is_valid().message(), "rollout.render_ids must be on (visibility metrics)");
  EXPECT_THROW(evaluate(world, baseline_pilot_factory("straight"), "straight", o), Error);
}

// In the arena every scenario is flown once per seed, to its goal.
TEST(Evaluate, ArenaFliesEveryScenarioPerSeedToItsGoal) {
  const auto world = sim::World::from_yaml_string(
      "name: mini-arena\nbase: arena\narena: true\n"
      "camera: {width: 160, height: 120, rate_hz: 10}\n"
      "scenarios:\n"
      "  - {name: empty, start: [0, 0], goal: [4, 0]}\n"
      "  - name: pole\n    start: [0, 0]\n    goal: [4, 0]\n"
      "    obstacles: [{kind: pole, x_m: 2, y_m: 0.05, radius_m: 0.08, height_m: 3}]\n",
      1);
  EvaluationOptions o = small_options(100.0, {1, 2});
  const auto specs = test_flights(world, o);
  ASSERT_EQ(specs.size(), 4u);
  EXPECT_EQ(specs[0].scenario, 0);
  EXPECT_EQ(specs[1].scenario, 1);
  EXPECT_EQ(specs[2].scenario, 0);
  EXPECT_NE(specs[0].seed, specs[2].seed);
  o.seeds = {1};
  o.rollout.teacher = full_map_expert();
  const auto r = evaluate(world, {}, "expert", o);
  ASSERT_EQ(r.flights.size(), 2u);
  for (const auto& f : r.flights) {
    EXPECT_TRUE(f.goal_reached) << "scenario " << f.spec.scenario;
    EXPECT_TRUE(f.collisions.empty()) << "scenario " << f.spec.scenario;
  }
  EXPECT_EQ(r.totals.failure_count(), 0);
}

TEST(Evaluate, SamePilotOnSameLinesGivesIdenticalMetrics) {
  const auto world = sim::World::from_yaml_string(testing::forest_yaml(0.12), 2);
  const EvaluationOptions o = small_options(25.0, {1, 2});
  auto a = evaluate(world, baseline_pilot_factory("flow-balance"), "flow-balance", o).to_json();
  EvaluationOptions one_thread = o;
  one_thread.threads = 1;
  auto b =
      evaluate(world, baseline_pilot_factory("flow-balance"), "flow-balance", one_thread).to_json();
  a.erase("seconds");
  b.erase("seconds");
  EXPECT_EQ(a, b);
  EXPECT_GT(a["trees_passed"].get<int>(), 0);
}

// The ranks of a job fly their shares of the lines, and rank 0 gathers them (flights, metrics and
// failure types, by name) into the result of one process.
TEST(Evaluate, RanksOfAJobGatherTheResultOfOneProcess) {
  const auto world = sim::World::from_yaml_string(testing::forest_yaml(0.2), 5);
  EvaluationOptions o = small_options(15.0, {1, 2, 3});
  o.threads = 1;
  const EvaluationResult one = evaluate(world, baseline_pilot_factory("straight"), "straight", o);
  ASSERT_FALSE(one.failure_types.empty());  // failure types go through the message too
  std::optional<EvaluationResult> gathered;
  testing::run_thread_team(2, [&](const Team& team) {
    EvaluationOptions mine = o;
    mine.team = &team;
    auto r = evaluate(world, baseline_pilot_factory("straight"), "straight", mine);
    if (team.leader()) gathered = std::move(r);
  });
  ASSERT_TRUE(gathered.has_value());
  EXPECT_EQ(gathered->failure_types, one.failure_types);
  ASSERT_EQ(gathered->per_flight.size(), one.per_flight.size());
  for (std::size_t i = 0; i < one.per_flight.size(); ++i)
    EXPECT_EQ(nlohmann::json(gathered->per_flight[i]), nlohmann::json(one.per_flight[i])) << i;
  auto a = one.to_json(), b = gathered->to_json();
  a.erase("seconds");
  b.erase("seconds");
  EXPECT_EQ(b, a);
}

// Straight flight through a dense forest fails; the expert who knows the whole map fails less,
// passes trees, and avoids most of them actively.
TEST(Evaluate, StraightFlightFailsAndTheFullMapExpertFailsLess) {
  const auto world = sim::World::from_yaml_string(testing::forest_yaml(0.2), 5);
  EvaluationOptions o = small_options(40.0, {1, 2});
  o.rollout.teacher = full_map_expert();
  const auto straight = evaluate(world, baseline_pilot_factory("straight"), "straight", o);
  const auto expert = evaluate(world, {}, "expert", o);
  EXPECT_GE(straight.totals.failure_count(), 3);
  EXPECT_LT(expert.totals.failure_count(), straight.totals.failure_count());
  EXPECT_GT(expert.totals.distance_per_failure(), straight.totals.distance_per_failure());
  EXPECT_EQ(straight.totals.flights, 2);
  EXPECT_GE(straight.totals.distance_m, 80.0);
  EXPECT_GE(expert.totals.distance_m, 80.0);
  // straight flight never steers: no tree is actively avoided
  EXPECT_EQ(straight.totals.actively_avoided, 0);
  EXPECT_EQ(straight.totals.strong_steps, 0);
  EXPECT_GT(expert.totals.strong_steps, 0);
  // failure types list every failure; labels exist for the straight pilot, not the expert
  EXPECT_EQ(static_cast<int>(straight.failure_types.size()), straight.totals.failure_count());
  EXPECT_TRUE(std::isnan(expert.imitation_mse));
  EXPECT_GT(straight.imitation_mse, 0.0);
  // no takeover in evaluation by default
  EXPECT_EQ(straight.totals.interventions, 0);
  int collisions = 0;
  for (const auto& f : straight.flights) collisions += static_cast<int>(f.collisions.size());
  EXPECT_EQ(collisions, straight.totals.failure_count());
}

TEST(Evaluate, JsonHasTheDocumentedKeysAndAgreesWithTheTotals) {
  const auto world = sim::World::from_yaml_string(testing::forest_yaml(0.2), 5);
  const auto r =
      evaluate(world, baseline_pilot_factory("straight"), "straight", small_options(20.0, {3}));
  const auto j = r.to_json();
  for (const char* key :
       {"format", "version", "pilot", "world", "flights", "distance_m", "failures", "failure_count",
        "distance_per_failure_m", "distance_per_failure_excluding_fov_and_foliage_m",
        "trees_passed", "metres_per_tree_passed", "actively_avoided_share", "interventions",
        "intervention_share", "imitation_mse", "seconds", "per_flight"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["format"], kEvaluationFormat);
  EXPECT_EQ(j["version"], kEvaluationVersion);
  EXPECT_EQ(j["pilot"], "straight");
  EXPECT_EQ(j["world"], "test-forest");
  int sum = 0;
  for (int t = 0; t < kFailureTypes; ++t) {
    const std::string name = to_string(static_cast<FailureType>(t));
    ASSERT_TRUE(j["failures"].contains(name)) << name;
    sum += j["failures"][name].get<int>();
  }
  EXPECT_EQ(sum, j["failure_count"].get<int>());
  ASSERT_EQ(j["per_flight"].size(), 1u);
  EXPECT_EQ(j["per_flight"][0]["flight_id"], 500001);
  EXPECT_EQ(j["per_flight"][0]["failures"], j["failure_count"]);
  const double per = j["distance_per_failure_m"].is_number()
                         ? j["distance_per_failure_m"].get<double>()
                         : std::numeric_limits<double>::infinity();
  EXPECT_DOUBLE_EQ(per, r.totals.distance_per_failure());
  // infinities and NaN are written as strings, so the file stays valid JSON
  EXPECT_EQ(nlohmann::json::parse(j.dump()), j);
  const auto table = metrics_table({r});
  EXPECT_NE(table.find("straight"), std::string::npos);
  EXPECT_NE(table.find("m/failure"), std::string::npos);
}

}  // namespace
}  // namespace forestpilot
