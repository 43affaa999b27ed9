// Tests apps/eval_command.cpp: `forestpilot evaluate`, its summary, its JSON and its errors, and
// the errors of `forestpilot reproduce`.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "../dagger/test_worlds.hpp"
#include "command_runner.hpp"

namespace forestpilot {
namespace {

using testing::run_forestpilot;

class EvalCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<testing::TempDir>("eval_command");
    world_ = path("tiny.yaml");
    testing::write_text(world_, testing::forest_yaml(0.15, "tiny-forest"));
  }
  std::string path(const std::string& name) const { return dir_->path(name); }
  std::string small() const { return " --world " + world_ + " --grid 5x3 "; }
  std::unique_ptr<testing::TempDir> dir_;
  std::string world_;
};

TEST_F(EvalCommand, ADescendingSeedRangeIsAnErrorNamingSeeds) {
  const auto r = run_forestpilot("evaluate" + small() + "--pilot straight --seeds 5-1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--seeds"), std::string::npos) << r.output;
  const auto junk = run_forestpilot("evaluate" + small() + "--pilot straight --seeds 1,x");
  EXPECT_EQ(junk.exit_code, 2) << junk.output;
  EXPECT_NE(junk.output.find("--seeds"), std::string::npos) << junk.output;
}

TEST_F(EvalCommand, NeedsExactlyOnePilot) {
  const auto none = run_forestpilot("evaluate" + small());
  EXPECT_EQ(none.exit_code, 2) << none.output;
  EXPECT_NE(none.output.find("--pilot"), std::string::npos) << none.output;
  const auto unknown = run_forestpilot("evaluate" + small() + "--pilot wizard");
  EXPECT_EQ(unknown.exit_code, 2) << unknown.output;
  EXPECT_NE(unknown.output.find("wizard"), std::string::npos) << unknown.output;
}

TEST_F(EvalCommand, PrintsTheMetricsTableAndWritesTheJson) {
  const auto r =
      run_forestpilot("evaluate" + small() + "--pilot straight --distance 15 --seeds 1,2 --out " +
                      path("eval.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("m/failure"), std::string::npos) << r.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(\nstraight\s+([0-9]+)m\s+([0-9]+))")))
      << r.output;
  EXPECT_GE(std::stoi(m[1]), 30);
  const int failures = std::stoi(m[2]);
  EXPECT_NE(r.output.find("failures by type: large tree "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("metrics: " + path("eval.json")), std::string::npos) << r.output;

  std::ifstream in(path("eval.json"));
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["pilot"], "straight");
  EXPECT_EQ(j["world"], "tiny-forest");
  EXPECT_EQ(j["flights"], 2);
  EXPECT_EQ(j["failure_count"], failures);
  EXPECT_EQ(j["per_flight"].size(), 2u);
}

// An unknown experiment is refused before anything runs or is written, naming the option.
TEST_F(EvalCommand, ReproduceRefusesAnUnknownExperimentNamingTheOption) {
  for (const std::string list : {"bogus", "park,bogus"}) {
    const auto r = run_forestpilot("reproduce --experiments " + list + " --out " + path("run"));
    EXPECT_EQ(r.exit_code, 2) << list << ": " << r.output;
    EXPECT_NE(r.output.find("--experiments"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("'bogus'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("arena, park, dense, features or beyond"), std::string::npos)
        << r.output;
    EXPECT_FALSE(std::filesystem::exists(path("run"))) << list;
  }
  const auto threads = run_forestpilot("reproduce --threads 0 --out " + path("run"));
  EXPECT_EQ(threads.exit_code, 2) << threads.output;
  EXPECT_NE(threads.output.find("threads"), std::string::npos) << threads.output;
  EXPECT_FALSE(std::filesystem::exists(path("run")));
}

}  // namespace
}  // namespace forestpilot
