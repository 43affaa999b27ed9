// Tests src/forestpilot/eval/reproduce.cpp: every experiment at a tiny scale in small worlds
// writes its runs, evaluations and the report, the files hold the numbers reproduce() returns,
// and the arena's test passes fly every scenario once per pass.
#include "forestpilot/eval/reproduce.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "../dagger/test_worlds.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"
#include "report_tables.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return nlohmann::json::parse(in);
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The 11 arena scenarios, 6.5 m each, flown at 1 m/s by a 160x120 camera at the control rate: a
// pass over them is 11 short flights.
std::string tiny_arena_yaml() {
  return "name: tiny-arena\nbase: arena\nflight: {speed_mps: 1.0}\n"
         "camera: {width: 160, height: 120, rate_hz: 10}\ncontrol: {rate_hz: 10}\n";
}

ExperimentScale tiny_scale() {
  ExperimentScale s;
  s.arena_test_rounds = 2;
  // 15 m per iteration: 150 frames, more than the 125 features of a 2 x 1 grid
  s.park_training_m = 45.0;
  s.park_test_m = 6.0;
  s.dense_training_m = 45.0;
  s.dense_test_m = 6.0;
  s.flights_per_iteration = 1;
  s.grid_x = 2;
  s.grid_y = 1;
  return s;
}

double number(const nlohmann::json& v) {
  if (v.is_number()) return v.get<double>();
  if (v == "inf") return std::numeric_limits<double>::infinity();
  return std::nan("");
}

// One evaluation in evaluation.json against the result reproduce() returned.
void expect_json_is(const nlohmann::json& j, const EvaluationResult& r) {
  SCOPED_TRACE(r.pilot);
  const MetricsTotals& t = r.totals;
  EXPECT_EQ(j.at("pilot"), r.pilot);
  EXPECT_EQ(j.at("world"), r.world);
  EXPECT_EQ(j.at("flights").get<int>(), t.flights);
  EXPECT_EQ(j.at("distance_m").get<double>(), t.distance_m);
  EXPECT_EQ(j.at("failure_count").get<int>(), t.failure_count());
  EXPECT_EQ(j.at("trees_passed").get<int>(), t.trees_passed);
  EXPECT_EQ(j.at("interventions").get<std::int64_t>(), t.interventions);
  EXPECT_EQ(number(j.at("distance_per_failure_m")), t.distance_per_failure());
  if (std::isnan(r.imitation_mse))
    EXPECT_EQ(j.at("imitation_mse"), "nan");
  else
    EXPECT_EQ(j.at("imitation_mse").get<double>(), r.imitation_mse);
  // the interval, from the Poisson quantiles computed here
  const auto e = testing::poisson_interval(t.distance_m, t.failure_count());
  const auto& interval = j.at("distance_per_failure_95_m");
  EXPECT_NEAR(number(interval[0]), e.low_m, 1e-6 * e.low_m);
  if (t.failure_count() > 0)
    EXPECT_NEAR(number(interval[1]), e.high_m, 1e-6 * e.high_m);
  else
    EXPECT_EQ(interval[1], "inf");
  const auto& flights = j.at("per_flight");
  ASSERT_EQ(flights.size(), r.flights.size());
  for (std::size_t i = 0; i < r.flights.size(); ++i) {
    EXPECT_EQ(flights[i].at("flight_id").get<std::int64_t>(), r.flights[i].spec.flight_id);
    EXPECT_EQ(flights[i].at("seed").get<std::uint64_t>(), r.flights[i].spec.seed);
    EXPECT_EQ(flights[i].at("distance_m").get<double>(), r.per_flight[i].distance_m);
    EXPECT_EQ(flights[i].at("distance_m").get<double>(), r.flights[i].distance_m);
    EXPECT_EQ(flights[i].at("failures").get<int>(),
              static_cast<int>(r.flights[i].collisions.size()));
    EXPECT_EQ(flights[i].at("goal_reached").get<bool>(), r.flights[i].goal_reached);
  }
}

void expect_jsons_are(const nlohmann::json& j, const std::vector<EvaluationResult>& rs) {
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), rs.size());
  for (std::size_t i = 0; i < rs.size(); ++i) expect_json_is(j[i], rs[i]);
}

// An iteration in state.json against the summary reproduce() returned.
void expect_state_is(const nlohmann::json& j, const IterationSummary& s) {
  SCOPED_TRACE(s.pilot);
  EXPECT_EQ(j.at("pilot"), s.pilot);
  EXPECT_EQ(j.at("flights").get<int>(), s.flights);
  EXPECT_EQ(j.at("distance_m").get<double>(), s.distance_m);
  EXPECT_EQ(j.at("collisions").get<int>(), s.collisions);
  EXPECT_EQ(j.at("interventions").get<std::int64_t>(), s.interventions);
  EXPECT_EQ(j.at("frames").get<std::int64_t>(), s.frames);
  if (std::isnan(s.imitation_mse))
    EXPECT_TRUE(j.at("imitation_mse").is_null());
  else
    EXPECT_EQ(j.at("imitation_mse").get<double>(), s.imitation_mse);
}

TEST(Reproduce, OptionsNameTheOffendingField) {
  TempDir dir("reproduce_options");
  ReproduceOptions o;
  o.out_dir = dir.path("run");
  EXPECT_TRUE(o.is_valid()) << o.is_valid().message();
  o.scale = tiny_scale();
  EXPECT_TRUE(o.is_valid()) << o.is_valid().message();
  const auto field_of = [](const Validity& v) { return v ? std::string() : v.invalid().field; };
  o.scale->arena_test_rounds = 0;
  EXPECT_EQ(field_of(o.is_valid()), "scale.arena_test_rounds");
  EXPECT_THROW(reproduce(o), Error);
  EXPECT_FALSE(fs::exists(o.out_dir));  // refused before anything is written
  o.scale = tiny_scale();
  o.scale->park_test_m = 0.0;
  EXPECT_EQ(field_of(o.is_valid()), "scale.park_test_m");
  o.scale = tiny_scale();
  o.scale->grid_y = 0;
  EXPECT_EQ(field_of(o.is_valid()), "scale.grid_y");
  o.scale = tiny_scale();
  o.worlds.park_test = "";
  EXPECT_EQ(o.is_valid().message(), "worlds.park_test must be named (a preset or a .yaml file)");
  o.worlds = {};
  o.experiments = {"arena", "bogus"};
  EXPECT_EQ(field_of(o.is_valid()), "experiments");
  EXPECT_NE(o.is_valid().message().find("'bogus'"), std::string::npos) << o.is_valid().message();

  // the arena experiment needs an arena world
  const std::string park = dir.path("park.yaml");
  testing::write_text(park, testing::forest_yaml(0.1, "not-an-arena"));
  o.experiments = {"arena"};
  o.worlds.arena = park;
  try {
    reproduce(o);
    ADD_FAILURE() << "a forest accepted as the arena";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not an arena"), std::string::npos) << e.what();
  }
}

// Every experiment at a tiny scale: the files it writes hold the numbers it returns.
TEST(Reproduce, TinyRunWritesEveryFileWithTheNumbersItReturns) {
  TempDir dir("reproduce");
  ReproduceOptions o;
  o.out_dir = dir.path("run");
  o.seed = 3;
  o.threads = 2;
  o.scale = tiny_scale();
  o.worlds.arena = dir.path("arena.yaml");
  o.worlds.park = dir.path("park.yaml");
  o.worlds.park_test = dir.path("park-test.yaml");
  o.worlds.dense = dir.path("dense.yaml");
  testing::write_text(o.worlds.arena, tiny_arena_yaml());
  testing::write_text(o.worlds.park, testing::forest_yaml(0.08, "tiny-park"));
  testing::write_text(o.worlds.park_test, testing::forest_yaml(0.15, "tiny-park-test"));
  testing::write_text(o.worlds.dense, testing::forest_yaml(0.2, "tiny-dense"));
  std::vector<std::string> lines;
  const ReproduceResult r = reproduce(o, [&](std::string_view l) { lines.emplace_back(l); });

  // the scale asked for, not the quick or the paper's
  EXPECT_EQ(r.scale.arena_test_rounds, 2);
  EXPECT_EQ(r.scale.park_training_m, 45.0);
  EXPECT_EQ(r.scale.grid_x, 2);
  ASSERT_EQ(r.experiments.size(), 3u);
  EXPECT_FALSE(lines.empty());
  const fs::path out(o.out_dir);
  const std::map<std::string, std::string> world_of = {
      {"arena", o.worlds.arena}, {"park", o.worlds.park}, {"dense", o.worlds.dense}};
  for (const auto& ex : r.experiments) {
    SCOPED_TRACE(ex.name);
    ASSERT_TRUE(world_of.count(ex.name));
    EXPECT_EQ(ex.world, world_of.at(ex.name));
    EXPECT_TRUE(ex.dagger.pending.empty());
    ASSERT_EQ(ex.dagger.iterations.size(), 3u);
    ASSERT_EQ(ex.per_iteration.size(), 3u);
    ASSERT_EQ(ex.test.size(), 5u);
    EXPECT_EQ(ex.test_second.size(), ex.name == "park" ? 5u : 0u);
    for (int n = 1; n <= 3; ++n) {
      const std::string it = std::to_string(n);
      EXPECT_TRUE(fs::exists(out / ex.name / "dagger" / ("iteration-" + it + ".db")));
      EXPECT_TRUE(fs::exists(out / ex.name / "dagger" / ("policy-" + it + ".json")));
    }
    EXPECT_TRUE(fs::exists(out / ex.name / "cloning" / "policy-1.json"));

    // evaluation.json: the returned evaluations, number for number
    const auto eval = read_json(out / ex.name / "evaluation.json");
    EXPECT_EQ(eval.at("format"), "forestpilot-experiment-evaluation");
    EXPECT_EQ(eval.at("version"), 1);
    EXPECT_EQ(eval.at("experiment"), ex.name);
    EXPECT_EQ(eval.at("world"), ex.world);
    expect_jsons_are(eval.at("per_iteration"), ex.per_iteration);
    expect_jsons_are(eval.at("test"), ex.test);
    if (ex.name == "park") expect_jsons_are(eval.at("test_" + o.worlds.park_test), ex.test_second);
    for (const auto& [key, value] : eval.items())
      EXPECT_TRUE(key == "format" || key == "version" || key == "experiment" || key == "world" ||
                  key == "per_iteration" || key == "test" ||
                  (ex.name == "park" && key == "test_" + o.worlds.park_test))
          << "unexpected key " << key;

    // state.json: DAgger's run, with its options and each stage
    const auto state = read_json(out / ex.name / "dagger" / "state.json");
    EXPECT_EQ(state.at("options").at("world"), ex.world);
    EXPECT_EQ(state.at("options").at("seed"), o.seed);
    EXPECT_EQ(state.at("options").at("flights_per_iteration"), 1);
    EXPECT_EQ(state.at("options").at("layout").at("grid"), nlohmann::json::array({2, 1}));
    ASSERT_EQ(state.at("iterations").size(), 3u);
    for (int n = 0; n < 3; ++n) {
      const auto& entry = state["iterations"][n];
      const auto& it = ex.dagger.iterations[n];
      expect_state_is(entry.at("collect"), it);
      EXPECT_EQ(entry.at("train").at("samples").get<std::int64_t>(), it.training.samples);
      EXPECT_EQ(entry.at("label").at("labelled").get<std::int64_t>(), it.labelled);
    }
    expect_state_is(state.at("validation"), ex.dagger.validation);
    EXPECT_EQ(ex.dagger.labelled_frames, ex.dagger.iterations.back().training.samples);

    // the training distance, split over the iterations; the test lines' distance per pilot
    if (ex.name != "arena") {
      EXPECT_DOUBLE_EQ(state["options"]["distance_per_iteration_m"].get<double>(), 15.0);
      for (const auto* rs : {&ex.test, &ex.test_second})
        for (const auto& e : *rs) {
          ASSERT_EQ(e.flights.size(), 1u) << e.pilot;
          EXPECT_DOUBLE_EQ(e.flights[0].spec.distance_m, 6.0) << e.pilot;
          EXPECT_GE(e.totals.distance_m, 6.0) << e.pilot;
        }
    }
  }

  // the arena: every DAgger iteration flew the 11 scenarios; with 2 test passes each test pilot
  // flew them twice, the second pass with the next seed
  const ExperimentResult& arena = r.experiments[0];
  ASSERT_EQ(arena.name, "arena");
  for (const auto& it : arena.dagger.iterations) EXPECT_EQ(it.flights, 11) << it.pilot;
  std::vector<const EvaluationResult*> arena_tests;
  for (const auto& e : arena.per_iteration) arena_tests.push_back(&e);
  for (const auto& e : arena.test) arena_tests.push_back(&e);
  for (const EvaluationResult* e : arena_tests) {
    SCOPED_TRACE(e->pilot);
    ASSERT_EQ(e->flights.size(), 22u);
    EXPECT_EQ(e->totals.flights, 22);
    std::set<std::uint64_t> seeds;
    for (std::size_t i = 0; i < 22; ++i) {
      const auto& spec = e->flights[i].spec;
      const auto scenario = static_cast<std::uint64_t>(i % 11);
      EXPECT_EQ(spec.scenario, static_cast<int>(scenario));
      EXPECT_EQ(spec.seed, derive_seed(o.seed + i / 11, "test", scenario)) << "flight " << i;
      seeds.insert(spec.seed);
    }
    EXPECT_EQ(seeds.size(), 22u);
  }

  // the ablation on the arena's DAgger data
  ASSERT_EQ(r.ablation.size(), 5u);
  EXPECT_EQ(r.ablation.front().removed, "none");
  EXPECT_EQ(r.ablation.front().change, 0.0);
  for (const auto& row : r.ablation) EXPECT_GT(row.heldout_mse, 0.0) << row.removed;

  // report.md: every experiment, the scale it ran at, the arena's goals over both passes
  const std::string md = slurp(out / "report.md");
  for (const std::string& heading : std::vector<std::string>{
           "## arena (" + o.worlds.arena + ", 1.00 m/s, 160x120)",
           "## park (" + o.worlds.park + ", 1.00 m/s, 160x120)", "## dense (",
           "## Feature ablation", "### Test flights: " + o.worlds.park_test + " (unseen forest)",
           "> **Custom scale**: park 45 m training / 6 m test, dense 45 m / 6 m, 2 test passes "
           "over the arena, 2x1 windows"})
    EXPECT_NE(md.find(heading), std::string::npos) << "missing: " << heading << "\n" << md;
  EXPECT_EQ(md.find("Quick scale"), std::string::npos);
  const auto rows = testing::table_rows(testing::report_section(md, "### Test flights: "));
  ASSERT_TRUE(rows.count("scenarios reaching the goal")) << md;
  const char* pilots[] = {"dagger", "cloning", "expert", "flow-balance", "straight"};
  for (int p = 0; p < 5; ++p) {
    const EvaluationResult* e = nullptr;
    for (const auto& t : arena.test)
      if (t.pilot == pilots[p]) e = &t;
    ASSERT_NE(e, nullptr) << pilots[p];
    int reached = 0;
    for (const auto& f : e->flights) reached += f.goal_reached && f.collisions.empty();
    EXPECT_EQ(rows.at("scenarios reaching the goal")[p + 2], std::to_string(reached) + "/22")
        << pilots[p];
  }
}

}  // namespace
}  // namespace forestpilot
