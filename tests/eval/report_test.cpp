// Tests src/forestpilot/eval/report.cpp: the report of a small real run has every table and
// figure it lists, and the figure primitives draw what they say.
#include "forestpilot/eval/report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "../dagger/test_worlds.hpp"
#include "forestpilot/eval/reproduce.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

TEST(Report, WindowContributionsSumToTheNormalizedPrediction) {
  const FeatureLayout layout = testing::small_features().layout();
  LinearModel m = testing::constant_model(layout, 0.25);
  std::vector<float> x(layout.dim());
  for (int i = 0; i < layout.dim(); ++i) {
    m.weights[i] = 0.001 * ((i * 37) % 11 - 5);
    m.normalization.mean[i] = 0.1 * (i % 3);
    m.normalization.scale[i] = 0.5 + (i % 4);
    x[i] = static_cast<float>(0.01 * (i % 17));
  }
  m.normalization.scale[3] = 0.0;  // a constant feature contributes nothing
  const LinearPolicy policy(m);
  const auto c = window_contributions(policy, layout, x);
  const auto groups = layout.groups().size();
  ASSERT_EQ(c.size(), (static_cast<std::size_t>(layout.window_count()) + 1) * groups);
  double sum = 0.0;
  for (double v : c) sum += v;
  double expected = 0.0;
  for (int i = 0; i < layout.dim(); ++i)
    if (m.normalization.scale[i] > 0)
      expected += m.weights[i] * (x[i] - m.normalization.mean[i]) / m.normalization.scale[i];
  EXPECT_NEAR(sum, expected, 1e-9);
  // with the offset, the shares add up to the command the policy flies
  EXPECT_NEAR(sum + policy.offset(), policy.predict_raw(x), 1e-9);
  // feature 0 is window 0's first group
  EXPECT_NE(c[0], 0.0);
}

TEST(Report, CommandLinesAreDrawnWhereTheCommandsPoint) {
  const cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat img = draw_command_lines(frame, 1.0, 0.0);  // policy full left, expert straight
  ASSERT_EQ(img.size(), frame.size());
  EXPECT_EQ(frame.at<cv::Vec3b>(60, 80), cv::Vec3b(0, 0, 0));  // the input is not drawn on
  const cv::Vec3b centre = img.at<cv::Vec3b>(60, 80);
  EXPECT_GT(centre[2], 150);  // red: the expert's line at the centre
  EXPECT_LT(centre[0], 100);
  const cv::Vec3b left = img.at<cv::Vec3b>(60, 1);
  EXPECT_EQ(left, cv::Vec3b(255, 255, 255));  // white: the policy's line at the left edge
  EXPECT_EQ(img.at<cv::Vec3b>(60, 150), cv::Vec3b(0, 0, 0));
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A whole report from small real runs: DAgger (2 iterations) and behaviour cloning in a small
// forest, every policy and baseline on the test lines, and the ablation on DAgger's data.
TEST(Report, SmallRunProducesEveryTableAndFigure) {
  TempDir dir("report");
  const std::string world_file = dir.path("world.yaml");
  testing::write_text(world_file, testing::forest_yaml(0.15, "report-forest"));

  ReproduceResult result;
  result.options.quick = true;
  result.options.seed = 2;
  result.options.threads = 2;
  result.options.out_dir = dir.path("report");
  result.scale = ExperimentScale::quick();
  result.scale.park_test_m = 20.0;  // the frames figure's flight
  result.scale.grid_x = 5;
  result.scale.grid_y = 3;

  ExperimentResult ex;
  ex.name = "park";
  ex.world = world_file;
  ex.speed_mps = 1.0;
  DaggerOptions d;
  d.world = world_file;
  d.seed = result.options.seed;
  d.iterations = 2;
  d.distance_per_iteration_m = 30.0;
  d.flights_per_iteration = 2;
  d.validation_distance_m = 10.0;
  {
    TrainerOptions t;
    t.lambda = 100.0;
    d.learner = std::make_shared<RidgeLearner>(t);
  }
  d.rollout.features = testing::small_features();
  d.out_dir = dir.path("dagger");
  ex.dagger = run_dagger(d);
  DaggerOptions bc = d;
  bc.out_dir = dir.path("cloning");
  ex.cloning = run_behaviour_cloning(bc, ex.dagger.labelled_frames);

  const auto world = sim::World::load(world_file, d.seed);
  EvaluationOptions eo;
  eo.distance_m = 20.0;
  eo.seeds = {1};
  eo.rollout.features = d.rollout.features;
  auto policy = [](const std::string& p, const std::string& name) {
    return policy_pilot_factory(load_policy(p), false, name);
  };
  for (const auto& it : ex.dagger.iterations)
    ex.per_iteration.push_back(evaluate(world, policy(it.model_path, "dagger"),
                                        "dagger-" + std::to_string(it.iteration), eo));
  ex.test.push_back(evaluate(world, policy(ex.dagger.best_model_path, "dagger"), "dagger", eo));
  ex.test.push_back(evaluate(world, policy(ex.cloning.best_model_path, "cloning"), "cloning", eo));
  ex.test.push_back(evaluate(world, {}, "expert", eo));
  ex.test.push_back(evaluate(world, baseline_pilot_factory("flow-balance"), "flow-balance", eo));
  ex.test.push_back(evaluate(world, baseline_pilot_factory("straight"), "straight", eo));
  result.experiments.push_back(ex);
  std::vector<std::string> dbs;
  for (int it = 1; it <= 2; ++it)
    dbs.push_back((fs::path(d.out_dir) / ("iteration-" + std::to_string(it) + ".db")).string());
  result.ablation = feature_ablation(dbs, {});
  result.ablation_data = "the test's two DAgger iterations";
  ASSERT_EQ(result.ablation.size(), 5u);

  write_report(result, result.options.out_dir);
  const std::string md_path = dir.path("report/report.md");
  ASSERT_TRUE(fs::exists(md_path));
  const std::string md = slurp(md_path);
  for (const char* heading :
       {"# forestpilot: the paper's experiments", "## park (", "### DAgger iterations",
        "### Test flights: ", "## Feature ablation", "## Speed (per control step",
        "| metric | paper (DAgger) | DAgger | cloning | expert | flow balance | straight |",
        "| removed | held-out imitation loss | change | paper |", "> **Quick scale**",
        "| validation | policy-2 | "})
    EXPECT_NE(md.find(heading), std::string::npos) << "missing: " << heading << "\n" << md;
  for (const char* row :
       {"| 1 | expert |", "| 2 | policy-1 |", "| m per failure (all) |", "| m per tree passed |",
        "| trees actively avoided |", "| failures: too narrow FOV |", "| flow |"})
    EXPECT_NE(md.find(row), std::string::npos) << "missing row: " << row;
  EXPECT_EQ(md.find("could not be drawn"), std::string::npos) << md;

  // every figure the report lists, each referenced and a readable PNG
  std::set<std::string> referenced;
  const std::regex image(R"(!\[[^\]]*\]\(([^)]+)\))");
  for (auto it = std::sregex_iterator(md.begin(), md.end(), image); it != std::sregex_iterator();
       ++it) {
    const std::string rel = (*it)[1];
    referenced.insert(rel);
    const fs::path p = fs::path(dir.path("report")) / rel;
    EXPECT_EQ(p.extension(), ".png") << rel;
    const cv::Mat img = cv::imread(p.string(), cv::IMREAD_COLOR);
    EXPECT_FALSE(img.empty()) << rel << " is not a readable image";
    if (!img.empty()) {
      EXPECT_GT(img.cols * img.rows, 100 * 100) << rel;
    }
  }
  for (const char* figure : {"trajectories_park", "distance_per_failure_park", "failure_types_park",
                             "frames_park", "contributions_park", "contribution_by_strength_park"})
    EXPECT_TRUE(referenced.count(std::string("figures/") + figure + ".png")) << "no " << figure;
}

}  // namespace
}  // namespace forestpilot
