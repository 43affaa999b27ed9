// Tests apps/features_command.cpp: `forestpilot features`, its formats and its errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "../vision/test_images.hpp"
#include "command_runner.hpp"

namespace forestpilot {
namespace {

using testing::run_forestpilot;

class FeaturesCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("forestpilot_features_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    const cv::Mat a = testing::forest_like_frame(320, 240, 2);
    cv::imwrite(path("a.png"), a);
    cv::imwrite(path("b.png"), testing::shifted(a, 2, 0));
    cv::imwrite(path("small.png"), testing::forest_like_frame(160, 120, 2));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(FeaturesCommand, TextPrintsOneValuePerLineInLayoutOrder) {
  const auto r = run_forestpilot("features " + path("b.png") + " --prev " + path("a.png"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::istringstream in(r.output);
  std::string line;
  int n = 0;
  double flow_mean_inner = 0;
  while (std::getline(in, line)) {
    // window (7, 3), flow mean |f| (offset 53 + 2)
    if (n == (3 * 15 + 7) * 58 + 55) flow_mean_inner = std::stod(line);
    ++n;
  }
  EXPECT_EQ(n, 6099);
  EXPECT_NEAR(flow_mean_inner, 2.0, 0.3);
}

TEST_F(FeaturesCommand, JsonCarriesTheLayoutAndCsvNamesTheColumns) {
  const auto j = run_forestpilot("features " + path("a.png") + " --format json --grid 5x3");
  ASSERT_EQ(j.exit_code, 0) << j.output;
  const auto doc = nlohmann::json::parse(j.output);
  EXPECT_EQ(doc["layout"]["dim"], 15 * 58 + 9);
  EXPECT_EQ(doc["values"].size(), 15u * 58 + 9);
  EXPECT_EQ(doc["layout"]["groups"][0]["name"], "radon");
  const auto c = run_forestpilot("features " + path("a.png") + " --format csv --without flow");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  EXPECT_EQ(c.output.rfind("radon[0],radon[1],", 0), 0u);
  EXPECT_EQ(c.output.find("flow["), std::string::npos);
}

TEST_F(FeaturesCommand, SimdSettingKeepsTheBitsAndABadValueIsAnError) {
  const std::string args = "features " + path("b.png") + " --prev " + path("a.png");
  const auto usual = run_forestpilot(args);
  ::setenv("FORESTPILOT_SIMD", "baseline", 1);
  const auto baseline = run_forestpilot(args);
  ::setenv("FORESTPILOT_SIMD", "sse9", 1);
  const auto bad = run_forestpilot(args);
  ::unsetenv("FORESTPILOT_SIMD");
  ASSERT_EQ(usual.exit_code, 0) << usual.output;
  ASSERT_EQ(baseline.exit_code, 0) << baseline.output;
  EXPECT_EQ(baseline.output, usual.output);  // %.9g round-trips a float: same text, same bits
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("FORESTPILOT_SIMD=sse9"), std::string::npos) << bad.output;
}

TEST_F(FeaturesCommand, BadInputNamesTheFileOrOption) {
  auto r = run_forestpilot("features " + path("missing.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("missing.png"), std::string::npos);
  EXPECT_NE(r.output.find("no such file"), std::string::npos);

  std::ofstream(path("not_an_image.png")) << "this is text";
  r = run_forestpilot("features " + path("not_an_image.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("not an image"), std::string::npos);

  r = run_forestpilot("features " + path("a.png") + " --prev " + path("small.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--prev"), std::string::npos);
  EXPECT_NE(r.output.find("same size"), std::string::npos);

  r = run_forestpilot("features " + path("small.png") + " --grid 100x7");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--grid 100x7"), std::string::npos);

  r = run_forestpilot("features " + path("a.png") + " --format yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--format"), std::string::npos);

  r = run_forestpilot("features " + path("a.png") + " --without colour");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("colour"), std::string::npos);

  // the memory and the latency compensation need a flight, not one frame
  for (const std::string beyond : {"--memory 0.5", "--latency-compensation 0.1"}) {
    r = run_forestpilot("features " + path("a.png") + " " + beyond);
    EXPECT_EQ(r.exit_code, 2) << beyond;
    EXPECT_NE(r.output.find("features of a flight"), std::string::npos) << r.output;
  }
}

}  // namespace
}  // namespace forestpilot
