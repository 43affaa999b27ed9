// Tests apps/dagger_command.cpp: `forestpilot fly` and `forestpilot dagger`, their summaries and
// their errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "../dagger/test_worlds.hpp"
#include "command_runner.hpp"

namespace forestpilot {
namespace {

using testing::run_forestpilot;

class DaggerCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<testing::TempDir>("dagger_command");
    world_ = path("tiny.yaml");
    testing::write_text(world_, testing::forest_yaml(0.1, "tiny-forest"));
  }
  std::string path(const std::string& name) const { return dir_->path(name); }
  // Options of a small flight: the tiny world and the coarse grid.
  std::string small() const { return " --world " + world_ + " --grid 5x3 "; }
  std::unique_ptr<testing::TempDir> dir_;
  std::string world_;
};

TEST_F(DaggerCommand, FlyWithoutOutIsAnErrorNamingOut) {
  const auto r = run_forestpilot("fly" + small() + "--pilot expert --distance 5");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
}

TEST_F(DaggerCommand, FlyRefusesAnExistingRecording) {
  testing::write_text(path("taken.db"), "x");
  const auto r =
      run_forestpilot("fly" + small() + "--pilot expert --distance 5 --out " + path("taken.db"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
  EXPECT_EQ(testing::read_bytes(path("taken.db")), "x");  // untouched
}

TEST_F(DaggerCommand, FlyRefusesAPolicyOfAnotherLayout) {
  FeatureOptions other = testing::small_features();
  other.grid_x = 4;
  other.grid_y = 2;
  testing::constant_model(other.layout(), 0.0).save(path("other.json"));
  const auto r = run_forestpilot("fly" + small() + "--policy " + path("other.json") +
                                 " --distance 5 --out " + path("f.db"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("other.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--policy"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(path("f.db")));
}

TEST_F(DaggerCommand, FlyRefusesAnUnknownPilot) {
  const auto r =
      run_forestpilot("fly" + small() + "--pilot wizard --distance 5 --out " + path("f.db"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--pilot"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("wizard"), std::string::npos) << r.output;
}

TEST_F(DaggerCommand, FlyRefusesANegativeDistance) {
  const auto r =
      run_forestpilot("fly" + small() + "--pilot expert --distance -5 --out " + path("f.db"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--distance"), std::string::npos) << r.output;
}

// Takeover needs the expert's labels: the conflict is named in the options' terms, and the refused
// run leaves no recording behind (else the retry would fail on an existing --out).
TEST_F(DaggerCommand, FlyWithTakeoverButNoLabelsIsRefusedWithoutLeavingARecording) {
  const auto r = run_forestpilot("fly" + small() + "--pilot straight --takeover --no-label " +
                                 "--distance 3 --out " + path("f.db"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(r.output.find("--takeover") != std::string::npos ||
              r.output.find("--no-label") != std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(path("f.db"))) << "a refused flight left its recording";
}

TEST_F(DaggerCommand, FlyPrintsASummaryAndWritesTheRecording) {
  const auto r = run_forestpilot(
      "fly" + small() + "--pilot flow-balance --distance 15 --takeover " + "--out " + path("f.db"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.output, m,
      std::regex(R"(flew 1 flight\(s\) in tiny-forest with flow-balance: ([0-9.]+) m)")))
      << r.output;
  EXPECT_GE(std::stod(m[1]), 15.0);
  EXPECT_NE(r.output.find("imitation loss vs the expert"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("interventions: "), std::string::npos) << r.output;
  ASSERT_TRUE(
      std::regex_search(r.output, m, std::regex(R"(recording: .*f\.db \(([0-9]+) frames\))")))
      << r.output;
  EXPECT_GE(std::stoi(m[1]), 150);  // 15 m at 1 m/s and 10 Hz
  EXPECT_TRUE(std::filesystem::exists(path("f.db")));
}

TEST_F(DaggerCommand, DaggerRunsResumesAndRefusesOtherOptions) {
  const std::string run = " --iterations 1 --distance-per-iteration 10 --flights 1 --lambda 100 " +
                          std::string("--threads 2 --out ") + path("run");
  const auto r = run_forestpilot("dagger" + small() + run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("iteration  pilot"), std::string::npos) << r.output;
  EXPECT_TRUE(std::regex_search(r.output, std::regex(R"(\n\s+1  expert\s+1\s)"))) << r.output;
  EXPECT_NE(r.output.find("best policy: policy-1"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(path("run/policy-1.json")));
  EXPECT_TRUE(std::filesystem::exists(path("run/state.json")));

  // the same directory again without --resume
  const auto again = run_forestpilot("dagger" + small() + run);
  EXPECT_EQ(again.exit_code, 2) << again.output;
  EXPECT_NE(again.output.find("--resume"), std::string::npos) << again.output;
  // --resume with another seed
  const auto other = run_forestpilot("dagger" + small() + run + " --seed 9 --resume");
  EXPECT_EQ(other.exit_code, 2) << other.output;
  EXPECT_NE(other.output.find("--resume"), std::string::npos) << other.output;
  EXPECT_NE(other.output.find("other options"), std::string::npos) << other.output;
  // --resume with the same options: nothing to fly, the same summary
  const auto same = run_forestpilot("dagger" + small() + run + " --resume");
  EXPECT_EQ(same.exit_code, 0) << same.output;
  EXPECT_NE(same.output.find("best policy: policy-1"), std::string::npos) << same.output;
}

// A policy trained with another camera than the vehicle's: exit 2 naming both cameras, and with
// the explicit override the flight goes on and says so.
TEST_F(DaggerCommand, FlyRefusesAPolicyOfAnotherCameraUnlessTold) {
  LinearModel m = testing::constant_model(testing::small_features().layout(), 0.0);
  m.camera = CameraSpec{640, 360, 30.0, 93.0};
  m.save(path("dense-camera.json"));
  const std::string fly = "fly" + small() + "--policy " + path("dense-camera.json") +
                          " --distance 3 --out " + path("f.db");
  const auto r = run_forestpilot(fly);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("640x360 at 30 Hz"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("160x120 at 10 Hz"), std::string::npos) << r.output;  // the tiny world
  EXPECT_NE(r.output.find("--allow-camera-mismatch"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(path("f.db")));
  const auto anyway = run_forestpilot(fly + " --allow-camera-mismatch");
  EXPECT_EQ(anyway.exit_code, 0) << anyway.output;
  EXPECT_NE(anyway.output.find("flown anyway"), std::string::npos) << anyway.output;
}

// DAgger on labels that nobody has written yet: it collects, then stops at the label stage with
// exit status 4 and says what it waits for; --resume says where it goes on.
TEST_F(DaggerCommand, DaggerWaitsForLabelsWithExitStatus4) {
  const std::string run =
      " --iterations 1 --distance-per-iteration 5 --flights 1 --lambda 100 "
      "--label-source human --frames png --out " +
      path("run");
  const auto r = run_forestpilot("dagger" + small() + run);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("waiting: iteration 1/1 waits for labels"), std::string::npos)
      << r.output;
  EXPECT_TRUE(std::filesystem::exists(path("run/iteration-1.db")));
  const auto again = run_forestpilot("dagger" + small() + run + " --resume");
  EXPECT_EQ(again.exit_code, 4) << again.output;
  EXPECT_NE(again.output.find("at iteration 1, stage label"), std::string::npos) << again.output;
}

TEST_F(DaggerCommand, DaggerRejectsAnUnknownLearnerOrFrameFormat) {
  const auto learner = run_forestpilot("dagger" + small() + "--learner magic --out " + path("a"));
  EXPECT_EQ(learner.exit_code, 2) << learner.output;
  EXPECT_NE(learner.output.find("--learner"), std::string::npos) << learner.output;
  EXPECT_NE(learner.output.find("ridge"), std::string::npos) << learner.output;
  const auto frames = run_forestpilot("dagger" + small() + "--frames gif --out " + path("b"));
  EXPECT_EQ(frames.exit_code, 2) << frames.output;
  EXPECT_NE(frames.output.find("--frames"), std::string::npos) << frames.output;
}

// The boosted learner in DAgger's train stage: its tree ensemble flies the second iteration.
TEST_F(DaggerCommand, DaggerTrainsAndFliesTheBoostedLearnersTrees) {
  const std::string run = " --iterations 2 --distance-per-iteration 10 --flights 2 --learner " +
                          std::string("boosted --out ") + path("run");
  const std::string options = " --learner-options '{\"rounds\":20,\"depth\":3,\"threads\":1}'";
  const auto r = run_forestpilot("dagger" + small() + run + options);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("policy-1.json on 103 frames (boosted)"), std::string::npos) << r.output;
  EXPECT_TRUE(std::regex_search(r.output, std::regex(R"(\n\s+2  policy-1\s)"))) << r.output;
  std::ifstream file(path("run/policy-2.json"));
  const nlohmann::json policy = nlohmann::json::parse(file);
  EXPECT_EQ(policy.at("format"), "forestpilot-tree-ensemble");
  EXPECT_GE(policy.at("trees").size(), 1u);
  EXPECT_EQ(policy.at("learner").at("rounds"), 20);
  // resuming with other learner options is refused
  const auto other = run_forestpilot("dagger" + small() + run + " --resume");
  EXPECT_EQ(other.exit_code, 2) << other.output;
  EXPECT_NE(other.output.find("other options"), std::string::npos) << other.output;
}

TEST_F(DaggerCommand, DaggerTrainsAndFliesTheCnnOnTheStoredFramesAndEvaluateTakesItsFile) {
  const std::string run = " --iterations 2 --distance-per-iteration 10 --flights 2 --learner cnn" +
                          std::string(" --out ") + path("run");
  const std::string options =
      " --learner-options '{\"epochs\":2,\"width\":32,\"height\":24,\"channels\":4}'";
  const auto r = run_forestpilot("dagger" + small() + run + options);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("policy-1.pt on 103 frames (cnn)"), std::string::npos) << r.output;
  EXPECT_TRUE(std::regex_search(r.output, std::regex(R"(\n\s+2  policy-1\s)"))) << r.output;
  const auto e = run_forestpilot("evaluate" + small() + " --policy " + path("run/policy-2.pt") +
                                 " --seeds 3 --distance 5");
  EXPECT_EQ(e.exit_code, 0) << e.output;
  EXPECT_NE(e.output.find("policy-2"), std::string::npos) << e.output;
  // a truncated file is a one-line error with exit status 2
  const std::string bytes = testing::read_bytes(path("run/policy-2.pt"));
  testing::write_text(path("truncated.pt"), bytes.substr(0, bytes.size() / 3));
  const auto t = run_forestpilot("evaluate" + small() + " --policy " + path("truncated.pt") +
                                 " --seeds 3 --distance 5");
  EXPECT_EQ(t.exit_code, 2) << t.output;
  EXPECT_NE(t.output.find("truncated.pt: not a readable TorchScript archive"), std::string::npos)
      << t.output;
  // the learner on pixels needs the frames in the recording
  const auto none = run_forestpilot("dagger" + small() + " --learner cnn --frames none --out " +
                                    path("no-frames"));
  EXPECT_EQ(none.exit_code, 2) << none.output;
  EXPECT_NE(none.output.find("--learner cnn trains on the camera frames"), std::string::npos)
      << none.output;
}

TEST_F(DaggerCommand, DaggerRejectsBadLearnerOptions) {
  const auto expect_error = [&](const std::string& args, const std::string& words) {
    const auto r = run_forestpilot("dagger" + small() + args + " --out " + path("run"));
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(words), std::string::npos) << args << "\n" << r.output;
    EXPECT_FALSE(std::filesystem::exists(path("run"))) << args;
  };
  expect_error("--learner boosted --learner-options '{rounds:3}'",
               "--learner-options '{rounds:3}' is not JSON");
  expect_error("--learner boosted --learner-options '[3]'", "must be a JSON object");
  expect_error("--learner boosted --learner-options '{\"depth\":99}'",
               "option depth must be a number in [1, 16]");
  expect_error("--learner boosted --lambda 3", "--lambda is ridge's");
  expect_error("--learner-options '{\"rounds\":3}'", "learner ridge: unknown option 'rounds'");
}

TEST_F(DaggerCommand, DaggerRejectsABadLambda) {
  const auto r = run_forestpilot("dagger" + small() + "--lambda fast --out " + path("run"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--lambda"), std::string::npos) << r.output;
}

TEST_F(DaggerCommand, AnUnknownTeacherListsTheKnownOnes) {
  const auto r = run_forestpilot("dagger" + small() + "--teacher robot --out " + path("run"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--teacher 'robot'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("human"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("expert"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(path("run") + "/state.json"));
}

TEST_F(DaggerCommand, BadExpertOptionsNameTheOption) {
  for (const std::string bad :
       {"--expert-blend -1", "--expert-memory -2", "--expert-horizon 0.5", "--expert-margin 0"}) {
    const auto r = run_forestpilot("dagger" + small() + bad + " --out " + path("run"));
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(path("run") + "/state.json")) << bad;
  }
}

TEST_F(DaggerCommand, BadBeyondOptionsNameTheOptionAndTheFix) {
  const auto expect_error = [&](const std::string& command, const std::string& args,
                                const std::string& words) {
    const auto r = run_forestpilot(command + small() + args + " --out " + path("run"));
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(words), std::string::npos) << args << "\n" << r.output;
    EXPECT_FALSE(std::filesystem::exists(path("run"))) << args;
  };
  expect_error("dagger", "--memory 2,0.5", "--memory must be increasing");
  expect_error("dagger", "--memory 0", "--memory must be in (0, 60] s");
  expect_error("fly", "--pilot expert --memory 90", "in (0, 60] s");
  expect_error("dagger", "--latency-compensation 3", "--latency-compensation must be in [0, 1] s");
  expect_error("dagger", "--wide-view 200", "--wide-view 200");
  expect_error("dagger", "--wide-view 150 --wide-view-cameras 7", "--wide-view-cameras 7");
  expect_error("fly", "--pilot expert --wide-view 150 --vehicle tello://127.0.0.1:1",
               "a drone flies its own camera");
}

// A policy trained with the memory and the wide camera flies only with them, and says so.
TEST_F(DaggerCommand, AMemoryAndWideViewPolicyFliesOnlyWithItsFeaturesAndCamera) {
  const std::string beyond = " --memory 0.5,2 --latency-compensation 0.1 --wide-view 150 ";
  const auto r = run_forestpilot("dagger" + small() + beyond +
                                 "--iterations 2 --distance-per-iteration 10 --flights 2 --out " +
                                 path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream file(path("run/policy-2.json"));
  const nlohmann::json policy = nlohmann::json::parse(file);
  EXPECT_EQ(policy.at("camera").at("views"), 3);
  EXPECT_EQ(policy.at("camera").at("hfov_deg"), 150.0);
  const auto& groups = policy.at("layout").at("groups");
  std::vector<std::string> names;
  for (const auto& g : groups) names.push_back(g.at("name"));
  for (const std::string g : {"memory_0.5s", "memory_2s", "ahead_command_history_0.1s",
                              "ahead_drift_0.1s", "command_history"})
    EXPECT_NE(std::find(names.begin(), names.end(), g), names.end()) << g;

  const std::string fly =
      "fly" + small() + "--policy " + path("run/policy-2.json") + " --distance 5 --out ";
  const auto same = run_forestpilot(fly + path("a.db") + beyond);
  EXPECT_EQ(same.exit_code, 0) << same.output;
  const auto no_memory = run_forestpilot(fly + path("b.db") + " --wide-view 150");
  EXPECT_EQ(no_memory.exit_code, 2) << no_memory.output;
  EXPECT_NE(no_memory.output.find("memory_0.5s"), std::string::npos) << no_memory.output;
  const auto narrow =
      run_forestpilot(fly + path("c.db") + " --memory 0.5,2 --latency-compensation 0.1");
  EXPECT_EQ(narrow.exit_code, 2) << narrow.output;
  EXPECT_NE(narrow.output.find("3 views"), std::string::npos) << narrow.output;
  EXPECT_FALSE(std::filesystem::exists(path("b.db")));
  EXPECT_FALSE(std::filesystem::exists(path("c.db")));
}

}  // namespace
}  // namespace forestpilot
