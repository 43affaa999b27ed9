// Tests src/forestpilot/eval/beyond.cpp: the arms are what their flags say, the combination takes
// the extensions that helped, and a tiny run trains and tests every arm on the same lines and
// writes the numbers it returns.
#include "forestpilot/eval/beyond.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../dagger/test_worlds.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/policy.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

const BeyondArm& arm_named(const std::vector<BeyondArm>& arms, const std::string& name) {
  const auto it =
      std::find_if(arms.begin(), arms.end(), [&](const BeyondArm& a) { return a.name == name; });
  if (it == arms.end()) throw Error("no arm " + name);
  return *it;
}

TEST(Beyond, EachArmChangesOneThingAgainstThePaper) {
  const auto arms = beyond_arms(15, 7);
  ASSERT_EQ(arms.size(), 7u);
  const BeyondArm& paper = arms.front();
  EXPECT_EQ(paper.name, "paper");
  EXPECT_TRUE(paper.flags.empty());
  EXPECT_EQ(paper.features.layout(), FeatureLayout::paper(15, 7));
  EXPECT_FALSE(paper.view.on());
  EXPECT_EQ(paper.learner, "ridge");

  const BeyondArm& memory = arm_named(arms, "memory");
  EXPECT_TRUE(memory.features.layout().has_group("memory_0.5s"));
  EXPECT_TRUE(memory.features.layout().has_group("memory_2s"));
  EXPECT_TRUE(memory.features.layout().has_group(kCommandHistory));
  EXPECT_EQ(memory.flags, "--memory 0.5,2");

  const BeyondArm& guarded = arm_named(arms, "memory-no-history");
  EXPECT_TRUE(guarded.features.layout().has_group("memory_2s"));
  EXPECT_FALSE(guarded.features.layout().has_group(kCommandHistory));  // the copycat guard
  EXPECT_NE(guarded.flags.find("--without command_history"), std::string::npos);

  const BeyondArm& wide = arm_named(arms, "wide");
  EXPECT_TRUE(wide.view.on());
  EXPECT_EQ(wide.view.views, 3);
  EXPECT_EQ(wide.view.hfov_deg, 150.0);
  EXPECT_EQ(wide.features.layout(), paper.features.layout());  // the same features, wider

  EXPECT_EQ(arm_named(arms, "boosted").learner, "boosted");
  EXPECT_EQ(arm_named(arms, "boosted").features.layout(), paper.features.layout());
  EXPECT_TRUE(arm_named(arms, "latency").features.layout().has_group("ahead_drift_0.1s"));
  // the network on pixels: the paper's layout (its flight features), not part of the combination
  const BeyondArm& cnn = arm_named(arms, "cnn");
  EXPECT_EQ(cnn.learner, "cnn");
  EXPECT_EQ(cnn.flags, "--learner cnn");
  EXPECT_EQ(cnn.features.layout(), paper.features.layout());
  EXPECT_FALSE(cnn.combinable);
  for (const auto& a : arms)
    EXPECT_TRUE(a.features.is_valid()) << a.name << ": " << a.features.is_valid().message();
}

TEST(Beyond, TheCombinationTakesWhatHelpedOrEverything) {
  const BeyondArm all = combined_arm({}, 15, 7);
  EXPECT_TRUE(all.features.layout().has_group("memory_2s"));
  EXPECT_FALSE(all.features.layout().has_group(kCommandHistory));  // guarded memory
  EXPECT_TRUE(all.view.on());
  EXPECT_EQ(all.learner, "boosted");
  EXPECT_GT(all.features.lookahead_s, 0.0);

  const BeyondArm some = combined_arm({"wide", "latency"}, 15, 7);
  EXPECT_FALSE(some.features.layout().has_group("memory_2s"));
  EXPECT_TRUE(some.view.on());
  EXPECT_EQ(some.learner, "ridge");
  EXPECT_GT(some.features.lookahead_s, 0.0);
  EXPECT_EQ(some.flags, "--wide-view 150 --latency-compensation 0.1");

  const BeyondArm memory = combined_arm({"memory"}, 15, 7);
  EXPECT_TRUE(memory.features.layout().has_group(kCommandHistory));  // the arm that helped
  EXPECT_FALSE(memory.view.on());
}

TEST(Beyond, OptionsAreChecked) {
  BeyondOptions o;
  EXPECT_EQ(o.is_valid().message(), "out_dir must be given");
  o.out_dir = "x";
  EXPECT_TRUE(o.is_valid()) << o.is_valid().message();
  o.test_lines = 0;
  EXPECT_EQ(o.is_valid().message(), "test_lines must be at least 1");
  EXPECT_THROW(run_beyond(o), Error);
}

TEST(Beyond, TinyRunTestsEveryArmOnTheSameLinesAndWritesWhatItReturns) {
  TempDir dir("beyond");
  BeyondOptions o;
  o.world = dir.path("dense.yaml");
  testing::write_text(o.world, testing::forest_yaml(0.2, "tiny-dense"));
  o.seed = 4;
  o.training_m = 36.0;
  o.flights_per_iteration = 1;
  o.test_m = 10.0;
  o.test_lines = 2;
  o.grid_x = 2;
  o.grid_y = 1;
  o.cnn_options = {{"epochs", 2}, {"width", 32}, {"height", 24}, {"channels", 4}};
  o.out_dir = dir.path("run");
  std::vector<std::string> lines;
  const BeyondReport r = run_beyond(o, [&](std::string_view l) { lines.emplace_back(l); });
  ASSERT_EQ(r.arms.size(), 8u);
  EXPECT_EQ(r.arms.front().arm.name, "paper");
  EXPECT_EQ(r.arms.back().arm.name, "combined");
  EXPECT_FALSE(lines.empty());

  const auto& paper_flights = r.arms.front().test.flights;
  ASSERT_EQ(paper_flights.size(), 2u);
  for (const auto& arm : r.arms) {
    SCOPED_TRACE(arm.arm.name);
    ASSERT_EQ(arm.dagger.iterations.size(), 3u);
    // the same test lines for every arm
    ASSERT_EQ(arm.test.flights.size(), paper_flights.size());
    for (std::size_t i = 0; i < paper_flights.size(); ++i) {
      EXPECT_EQ(arm.test.flights[i].spec.seed, paper_flights[i].spec.seed);
      EXPECT_EQ(arm.test.flights[i].spec.flight_id, paper_flights[i].spec.flight_id);
      EXPECT_DOUBLE_EQ(arm.test.flights[i].spec.distance_m, 5.0);
    }
    EXPECT_GT(arm.features_ms_per_step, 0.0);
    // the policy is the arm's: its layout and camera
    const auto policy = load_policy(arm.dagger.iterations.back().model_path);
    const PolicyInfo& info = policy->info();
    EXPECT_EQ(info.layout, arm.arm.features.layout());
    ASSERT_TRUE(info.camera.has_value());
    EXPECT_EQ(info.camera->views, arm.arm.view.on() ? 3 : 1);
    EXPECT_EQ(info.format == "forestpilot-tree-ensemble", arm.arm.learner == "boosted");
    EXPECT_EQ(info.format == "forestpilot-cnn", arm.arm.learner == "cnn");
  }

  // evaluation.json holds what run_beyond returned
  std::ifstream in(fs::path(o.out_dir) / "beyond" / "evaluation.json");
  ASSERT_TRUE(in.good());
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("format"), "forestpilot-beyond-evaluation");
  EXPECT_EQ(j.at("version"), 1);
  ASSERT_EQ(j.at("arms").size(), r.arms.size());
  for (std::size_t i = 0; i < r.arms.size(); ++i) {
    EXPECT_EQ(j["arms"][i].at("arm"), r.arms[i].arm.name);
    EXPECT_EQ(j["arms"][i].at("flags"), r.arms[i].arm.flags);
    EXPECT_EQ(j["arms"][i].at("test").at("failure_count").get<int>(),
              r.arms[i].test.totals.failure_count());
  }
  EXPECT_EQ(j.at("helped").size(), r.helped.size());

  // the report's section: a row per arm with its interval
  const std::string md = beyond_section(r, o);
  for (const auto& arm : r.arms) {
    EXPECT_NE(md.find("| " + arm.arm.name + " |"), std::string::npos) << arm.arm.name;
    EXPECT_NE(md.find(arm.test.totals.per_failure().str()), std::string::npos) << arm.arm.name;
  }

  // a second call resumes every arm from disk: the same numbers
  const BeyondReport again = run_beyond(o);
  for (std::size_t i = 0; i < r.arms.size(); ++i)
    EXPECT_EQ(again.arms[i].test.totals.failure_count(), r.arms[i].test.totals.failure_count());
}

}  // namespace
}  // namespace forestpilot
