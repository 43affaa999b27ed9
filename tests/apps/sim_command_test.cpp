// Tests apps/sim_command.cpp: `forestpilot sim render` writes the frames and the map it says it
// wrote, `sim info` prints a world's measured densities, and their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>

#include "../dagger/test_worlds.hpp"
#include "command_runner.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::run_forestpilot;

class SimCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<testing::TempDir>("sim_command");
    world_ = path("tiny.yaml");
    testing::write_text(world_, testing::forest_yaml(0.1, "tiny-forest"));
  }
  std::string path(const std::string& name) const { return dir_->path(name); }
  std::unique_ptr<testing::TempDir> dir_;
  std::string world_;
};

std::set<std::string> files_in(const std::string& dir, const std::string& prefix) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0) out.insert(name);
  }
  return out;
}

TEST_F(SimCommand, RenderWritesTheFramesAndTheMapItReports) {
  const std::string out = path("render");
  const auto r = run_forestpilot("sim render --world " + world_ +
                                 " --seed 4 --seconds 3 --every 4 --buffers --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.output, m,
      std::regex(
          R"(world tiny-forest seed 4: ([0-9]+) control steps, ([0-9]+) frames of 160x120 in (.*)/\n)")))
      << r.output;
  const int steps = std::stoi(m[1]), saved = std::stoi(m[2]);
  EXPECT_EQ(m[3].str(), out);
  EXPECT_NEAR(steps, 30, 1);  // 3 s at 10 Hz
  ASSERT_TRUE(
      std::regex_search(r.output, m, std::regex(R"(\nflown ([0-9.]+) m, ([0-9]+) collisions)")))
      << r.output;
  EXPECT_NEAR(std::stod(m[1]), 3.0, 0.5);  // 1 m/s
  EXPECT_NE(r.output.find("map: " + out + "/map.png"), std::string::npos) << r.output;

  // every 4th step's frame and nothing else, with its depth and id images
  std::set<std::string> frames, depth, ids;
  for (int step = 0; step < steps; step += 4) {
    char name[32];
    std::snprintf(name, sizeof(name), "_%05d.png", step);
    frames.insert(std::string("frame") + name);
    depth.insert(std::string("depth") + name);
    ids.insert(std::string("ids") + name);
  }
  EXPECT_EQ(static_cast<int>(frames.size()), saved);
  EXPECT_EQ(files_in(out, "frame_"), frames);
  EXPECT_EQ(files_in(out, "depth_"), depth);
  EXPECT_EQ(files_in(out, "ids_"), ids);
  for (const auto& f : frames) {
    const cv::Mat img = cv::imread(out + "/" + f, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << f;
    EXPECT_EQ(img.cols, 160);
    EXPECT_EQ(img.rows, 120);
  }
  const cv::Mat map = cv::imread(out + "/map.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(map.empty());
  EXPECT_GT(map.cols, 100);
  EXPECT_GT(map.rows, 100);

  // the same seed renders the same frames; without --buffers only the frames
  const std::string again = path("again");
  const auto r2 = run_forestpilot("sim render --world " + world_ +
                                  " --seed 4 --seconds 3 --every 4 --out " + again);
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_EQ(files_in(again, "frame_"), frames);
  EXPECT_TRUE(files_in(again, "depth_").empty());
  const std::string last = *frames.rbegin();
  EXPECT_EQ(testing::read_bytes(out + "/" + last), testing::read_bytes(again + "/" + last));
}

TEST_F(SimCommand, RenderFliesTheCommandsOfAFile) {
  // full left from a file against no command at all: the first frames are the same, the 20th
  // is seen from elsewhere
  std::string commands = "# full left\n";
  for (int i = 0; i < 40; ++i) commands += "1\n";
  testing::write_text(path("left.txt"), commands);
  const std::string render = "sim render --world " + world_ + " --seconds 2.5 --every 20 ";
  const auto left = run_forestpilot(render + "--command file --command-file " + path("left.txt") +
                                    " --out " + path("left"));
  ASSERT_EQ(left.exit_code, 0) << left.output;
  const auto zero = run_forestpilot(render + "--command zero --out " + path("zero"));
  ASSERT_EQ(zero.exit_code, 0) << zero.output;
  const std::set<std::string> both = {"frame_00000.png", "frame_00020.png"};
  EXPECT_EQ(files_in(path("left"), "frame_"), both);
  EXPECT_EQ(files_in(path("zero"), "frame_"), both);
  EXPECT_EQ(testing::read_bytes(path("left/frame_00000.png")),
            testing::read_bytes(path("zero/frame_00000.png")));
  EXPECT_NE(testing::read_bytes(path("left/frame_00020.png")),
            testing::read_bytes(path("zero/frame_00020.png")));

  // a bad line is an error naming the file and the line
  testing::write_text(path("bad.txt"), "0.5\nleft\n");
  const auto bad = run_forestpilot("sim render --world " + world_ +
                                   " --seconds 1 --command file --command-file " + path("bad.txt") +
                                   " --out " + path("bad"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find(path("bad.txt") + ":2"), std::string::npos) << bad.output;
  const auto no_file = run_forestpilot("sim render --world " + world_ +
                                       " --seconds 1 --command file --out " + path("bad"));
  EXPECT_EQ(no_file.exit_code, 2) << no_file.output;
  EXPECT_NE(no_file.output.find("--command-file"), std::string::npos) << no_file.output;
}

TEST_F(SimCommand, RenderErrorsNameTheOption) {
  for (const std::string bad : {"--seconds 0", "--every 0", "--command wiggle"}) {
    const auto r =
        run_forestpilot("sim render --world " + world_ + " " + bad + " --out " + path("x"));
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << r.output;
  }
  const auto world = run_forestpilot("sim render --world nowhere --out " + path("x"));
  EXPECT_EQ(world.exit_code, 2) << world.output;
  EXPECT_NE(world.output.find("nowhere"), std::string::npos) << world.output;
  EXPECT_FALSE(fs::exists(path("x")));
}

// The printed densities are the world's own measurement, and near the preset's 1 tree per 100 m^2.
TEST_F(SimCommand, InfoPrintsTheMeasuredDensitiesOfAPreset) {
  const auto r = run_forestpilot("sim info --world park-test --seed 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("world park-test (seed 2)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("camera 320x240 93 deg at 15 Hz, control 10 Hz"), std::string::npos)
      << r.output;
  const sim::WorldStats st = sim::World::load("park-test", 2).measure(300.0);
  char line[96];
  std::snprintf(line, sizeof(line), "measured over %.0f m^2 (%d tiles", st.area_m2, st.tiles);
  EXPECT_NE(r.output.find(line), std::string::npos) << line << "\n" << r.output;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.output, m, std::regex(R"(trees\s+([0-9.]+) /m\^2\s+\(1 per ([0-9.]+) m\^2\))")))
      << r.output;
  const double trees = std::stod(m[1]);
  EXPECT_NEAR(trees, st.per_m2[0], 5e-6);
  EXPECT_NEAR(trees, 1.0 / 100.0, 0.05 / 100.0);
  EXPECT_NEAR(std::stod(m[2]), 1.0 / st.per_m2[0], 0.05);
  for (const auto& [label, value] :
       {std::pair<std::string, double>{"large", st.large_trees_per_m2},
        {"thin", st.thin_trees_per_m2},
        {"branch", st.per_m2[static_cast<int>(sim::ObstacleKind::branch)]},
        {"rock", st.per_m2[static_cast<int>(sim::ObstacleKind::rock)]}}) {
    ASSERT_TRUE(
        std::regex_search(r.output, m, std::regex("\n\\s+" + label + "\\s+([0-9.]+) /m\\^2")))
        << label << "\n"
        << r.output;
    EXPECT_NEAR(std::stod(m[1]), value, 5e-6) << label;
  }
  EXPECT_NEAR(st.large_trees_per_m2 + st.thin_trees_per_m2, st.per_m2[0], 1e-9);

  // the arena lists its scenarios and has no forest to measure
  const auto arena = run_forestpilot("sim info --world arena");
  ASSERT_EQ(arena.exit_code, 0) << arena.output;
  EXPECT_NE(arena.output.find("11 scenarios: empty(0) one-centre(1)"), std::string::npos)
      << arena.output;
  EXPECT_EQ(arena.output.find("measured over"), std::string::npos) << arena.output;
  const auto bad = run_forestpilot("sim info --world park --half-size 0");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--half-size"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace forestpilot
