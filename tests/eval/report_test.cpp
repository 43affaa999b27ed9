// Tests src/forestpilot/eval/report.cpp: the report of a small real run has every table and
// figure it lists, its numbers are those of the runs (recomputed here from the flights, the
// recordings and the model files), the ranking sentences follow the intervals, and the figure
// primitives draw what they say.
#include "forestpilot/eval/report.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "../dagger/query.hpp"
#include "../dagger/test_worlds.hpp"
#include "forestpilot/eval/reproduce.hpp"
#include "report_tables.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// Each (window, group) cell is the sum of w_i (x_i - m_i) / s_i over that window's values of the
// group, found here by walking the documented layout (window by window, the visual groups in
// order, then the flight groups), not through the layout's index tables.
void expect_contributions_match_a_direct_loop(const FeatureLayout& layout) {
  SCOPED_TRACE(layout.describe());
  LinearModel m = testing::constant_model(layout, 0.25);
  std::vector<float> x(layout.dim());
  for (int i = 0; i < layout.dim(); ++i) {
    m.weights[i] = 0.001 * ((i * 37) % 11 - 5);
    m.normalization.mean[i] = 0.1 * (i % 3);
    m.normalization.scale[i] = 0.5 + (i % 4);
    x[i] = static_cast<float>(0.01 * (i % 17));
  }
  m.normalization.scale[3] = 0.0;  // a constant feature contributes nothing
  m.normalization.scale[layout.dim() - 2] = 0.0;
  const LinearPolicy policy(m);
  const auto c = window_contributions(policy, layout, x);
  const int groups = static_cast<int>(layout.groups().size());
  const int windows = layout.window_count();
  ASSERT_EQ(c.size(), static_cast<std::size_t>(windows + 1) * groups);

  auto term = [&](int i) {
    const double s = m.normalization.scale[i];
    return s > 0 ? m.weights[i] * (x[i] - m.normalization.mean[i]) / s : 0.0;
  };
  std::vector<double> expected(c.size(), 0.0);
  std::vector<int> terms(c.size(), 0);
  int i = 0;
  for (int w = 0; w < windows; ++w)
    for (int g = 0; g < groups; ++g)
      if (layout.groups()[g].per_window)
        for (int j = 0; j < layout.groups()[g].size; ++j, ++i) {
          expected[static_cast<std::size_t>(w) * groups + g] += term(i);
          ++terms[static_cast<std::size_t>(w) * groups + g];
        }
  for (int g = 0; g < groups; ++g)
    if (!layout.groups()[g].per_window)
      for (int j = 0; j < layout.groups()[g].size; ++j, ++i) {
        expected[static_cast<std::size_t>(windows) * groups + g] += term(i);
        ++terms[static_cast<std::size_t>(windows) * groups + g];
      }
  ASSERT_EQ(i, layout.dim());
  double total = 0.0;
  int nonzero = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_NEAR(c[k], expected[k], 1e-12)
        << "window " << k / groups << ", group " << layout.groups()[k % groups].name;
    if (terms[k] == 0) {
      EXPECT_EQ(c[k], 0.0) << "cell " << k << " holds no feature";
    }
    nonzero += expected[k] != 0.0;
    total += c[k];
  }
  EXPECT_GT(nonzero, windows);  // the cells differ: a sum in the wrong cell would show
  // with the offset, the shares add up to the command the policy flies
  EXPECT_NEAR(total + policy.offset(), policy.predict_raw(x), 1e-9);
}

TEST(Report, WindowContributionsSumToTheNormalizedPrediction) {
  expect_contributions_match_a_direct_loop(testing::small_features().layout());
  // with groups left out the offsets close up
  GroupSelection some;
  some.laws = false;
  some.drift = false;
  expect_contributions_match_a_direct_loop(FeatureLayout::paper(4, 2, some));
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

TEST(Report, SaliencyIsBrightWhereTheCommandDependsOnThePixels) {
  const cv::Mat frame(90, 160, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat map(90, 160, CV_32F, cv::Scalar(1e-4));
  map(cv::Rect(20, 30, 12, 12)).setTo(0.5);  // the network looks here
  const cv::Mat img = draw_saliency(frame, map);
  ASSERT_EQ(img.size(), frame.size());
  ASSERT_EQ(img.type(), CV_8UC3);
  const cv::Vec3b hot = img.at<cv::Vec3b>(36, 26), cold = img.at<cv::Vec3b>(36, 120);
  EXPECT_GT(hot[2] + hot[1], cold[2] + cold[1] + 150);  // yellow-white against near black
  EXPECT_EQ(frame.at<cv::Vec3b>(36, 26), cv::Vec3b(100, 100, 100));  // the input is untouched
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A whole report's input from small real runs: DAgger (2 iterations) and behaviour cloning in a
// small forest, every policy and baseline on the test lines, and the ablation on DAgger's data.
// The runs' directories are dir/dagger and dir/cloning; the report goes to dir/report.
ReproduceResult small_run(const TempDir& dir) {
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
  return result;
}

// Every table and figure of the report of small_run() (its markdown `md`, in `report_dir`).
void expect_every_table_and_figure(const std::string& md, const fs::path& report_dir) {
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
    const fs::path p = report_dir / rel;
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

// ---- the report's numbers against our own computation ----

const char* const kPilots[] = {"dagger", "cloning", "expert", "flow-balance", "straight"};

const EvaluationResult& pilot_result(const std::vector<EvaluationResult>& rs,
                                     const std::string& pilot) {
  for (const auto& r : rs)
    if (r.pilot == pilot) return r;
  ADD_FAILURE() << "no result of " << pilot;
  static const EvaluationResult none;
  return none;
}

// A cell printed with printf's "%.<decimals>f" holds `expected`.
void expect_printed(const std::string& cell, double expected, int decimals,
                    const std::string& what) {
  std::size_t used = 0;
  double v = std::nan("");
  try {
    v = std::stod(cell, &used);
  } catch (const std::exception&) {
  }
  ASSERT_TRUE(used > 0 && used == cell.size()) << what << ": '" << cell << "' is not a number";
  EXPECT_NEAR(v, expected, 0.5 * std::pow(10.0, -decimals) + 1e-9) << what << ": '" << cell << "'";
}

// A distance-per-failure cell holds D / k and the exact Poisson 95% interval.
void expect_interval_cell(const std::string& cell, double distance_m, int failures,
                          const std::string& what) {
  const auto parsed = testing::parse_interval_cell(cell);
  ASSERT_TRUE(parsed) << what << ": '" << cell << "'";
  const auto e = testing::poisson_interval(distance_m, failures);
  EXPECT_EQ(parsed->none, failures == 0) << what << ": '" << cell << "'";
  if (failures == 0) {
    EXPECT_NEAR(parsed->distance_m, distance_m, 0.5 + 1e-9) << what;
  } else {
    EXPECT_NEAR(parsed->value_m, e.value_m, 0.05 + 1e-9) << what << ": '" << cell << "'";
    EXPECT_NEAR(parsed->high_m, e.high_m, 0.05 + 1e-9) << what << ": '" << cell << "'";
  }
  EXPECT_NEAR(parsed->low_m, e.low_m, 0.05 + 1e-9) << what << ": '" << cell << "'";
}

// What the metrics of a test-flight column come to, summed here over the flights.
struct Column {
  double distance_m = 0.0;
  int failures = 0, fov = 0, foliage = 0, passed = 0, active = 0;
  double sse = 0.0;
  std::int64_t labelled = 0;
};

Column column_of(const EvaluationResult& r) {
  Column c;
  for (const auto& f : r.flights) {
    c.distance_m += f.distance_m;
    // no takeover on test lines: every collision is a failure
    c.failures += static_cast<int>(f.collisions.size());
    c.sse += f.imitation_sse;
    c.labelled += f.labelled;
  }
  for (const auto& f : r.per_flight) {
    c.passed += f.trees_passed;
    c.active += f.actively_avoided;
  }
  for (const FailureType t : r.failure_types) {
    c.fov += t == FailureType::too_narrow_fov;
    c.foliage += t == FailureType::leaves_and_branches;
  }
  EXPECT_EQ(static_cast<int>(r.failure_types.size()), c.failures) << r.pilot;
  return c;
}

// The test-flight table of `section` (and its ranking sentences) against the flights of `rs`.
void expect_test_table(const std::string& section, const std::vector<EvaluationResult>& rs) {
  const auto rows = testing::table_rows(section);
  for (const char* name :
       {"distance flown (m)", "failures", "m per failure (all)",
        "m per failure (excl. FOV, branches)", "m per tree passed", "trees actively avoided",
        "failures: too narrow FOV", "failures: leaves and branches", "imitation loss vs expert"}) {
    ASSERT_TRUE(rows.count(name)) << "no row '" << name << "' in\n" << section;
    ASSERT_EQ(rows.at(name).size(), 7u) << name;
  }
  std::map<std::string, testing::PoissonInterval> intervals;
  for (int p = 0; p < 5; ++p) {
    const std::string pilot = kPilots[p];
    SCOPED_TRACE(pilot);
    const Column c = column_of(pilot_result(rs, pilot));
    auto cell = [&](const char* row) { return rows.at(row)[p + 2]; };
    expect_printed(cell("distance flown (m)"), c.distance_m, 1, "distance");
    EXPECT_EQ(cell("failures"), std::to_string(c.failures));
    expect_interval_cell(cell("m per failure (all)"), c.distance_m, c.failures, "all");
    expect_interval_cell(cell("m per failure (excl. FOV, branches)"), c.distance_m,
                         c.failures - c.fov - c.foliage, "excl.");
    if (c.passed > 0) {
      expect_printed(cell("m per tree passed"), c.distance_m / c.passed, 1, "per tree");
      const std::string active = cell("trees actively avoided");
      ASSERT_FALSE(active.empty());
      EXPECT_EQ(active.back(), '%');
      expect_printed(active.substr(0, active.size() - 1), 100.0 * c.active / c.passed, 0, "active");
    } else {
      EXPECT_EQ(cell("trees actively avoided"), "-");
    }
    for (const auto& [row, count] : {std::pair<const char*, int>{"failures: too narrow FOV", c.fov},
                                     {"failures: leaves and branches", c.foliage}}) {
      const std::string share = cell(row);
      if (c.failures > 0)
        expect_printed(share.substr(0, share.size() - 1), 100.0 * count / c.failures, 0, row);
      else
        EXPECT_EQ(share, "-") << row;
    }
    if (c.labelled > 0)
      expect_printed(cell("imitation loss vs expert"), c.sse / static_cast<double>(c.labelled), 4,
                     "imitation");
    else
      EXPECT_EQ(cell("imitation loss vs expert"), "-");  // the expert labels itself
    intervals[pilot] = testing::poisson_interval(c.distance_m, c.failures);
  }
  for (const char* other : {"cloning", "flow-balance", "straight"}) {
    const std::string sentence =
        testing::ranking_sentence(other, intervals.at("dagger"), intervals.at(other));
    EXPECT_NE(section.find(sentence), std::string::npos) << "missing: " << sentence << "\n"
                                                         << section;
  }
}

// A number of a recording, by SQL.
double sql(const std::string& db, const std::string& query) {
  const auto row = testing::query_row(db, query);
  EXPECT_EQ(row.size(), 1u) << db << ": " << query;
  return row.empty() ? std::nan("") : row[0];
}

// The imitation loss of the pilot in control on a recording: its commands against the expert's
// labels, over the frames a policy flew.
double recorded_imitation(const std::string& db) {
  return sql(
      db,
      "SELECT AVG((f.policy_command - l.value) * (f.policy_command - l.value)) FROM frames f "
      "JOIN labels l ON l.segment_id = f.segment_id AND l.frame_index = f.frame_index "
      "AND l.source = 'expert' WHERE f.policy_command IS NOT NULL");
}

// One row of the DAgger table against its recording `db` (and, for iterations, its flights).
void expect_iteration_row(const std::vector<std::string>& row, const IterationSummary& it,
                          const std::string& db, bool trained) {
  SCOPED_TRACE(db);
  ASSERT_EQ(row.size(), 10u);
  EXPECT_EQ(row[1], it.pilot);
  const int flights = static_cast<int>(sql(db, "SELECT COUNT(DISTINCT flight_id) FROM segments"));
  EXPECT_EQ(row[2], std::to_string(flights));
  double distance = it.distance_m;
  int collisions = it.collisions;
  if (!it.results.empty()) {  // flown by this run: sum the flights
    EXPECT_EQ(static_cast<int>(it.results.size()), flights);
    distance = 0.0;
    collisions = 0;
    for (const auto& f : it.results) {
      distance += f.distance_m;
      collisions += static_cast<int>(f.collisions.size());
    }
  }
  expect_printed(row[3], distance, 1, "distance");
  EXPECT_EQ(row[4], std::to_string(collisions));
  EXPECT_EQ(row[5], std::to_string(static_cast<std::int64_t>(
                        sql(db, "SELECT COALESCE(SUM(intervention), 0) FROM frames"))));
  const int with = static_cast<int>(
      sql(db,
          "SELECT COUNT(DISTINCT s.flight_id) FROM segments s JOIN frames f USING (segment_id) "
          "WHERE f.intervention = 1"));
  EXPECT_EQ(row[6], std::to_string(with) + "/" + std::to_string(flights));
  EXPECT_EQ(row[7],
            std::to_string(static_cast<std::int64_t>(sql(db, "SELECT COUNT(*) FROM frames"))));
  if (it.pilot == "expert")
    EXPECT_EQ(row[8], "-");
  else
    expect_printed(row[8], recorded_imitation(db), 4, "imitation");
  if (trained) {
    std::ifstream in(it.model_path);
    const auto model = nlohmann::json::parse(in);
    expect_printed(row[9], model.at("lambda").get<double>(), 1, "lambda");
  } else {
    EXPECT_EQ(row[9], "-");
  }
}

void expect_dagger_table(const std::string& section, const DaggerSummary& dagger,
                         const DaggerSummary& cloning) {
  const auto rows = testing::table_rows(section);
  ASSERT_FALSE(dagger.iterations.empty());
  const fs::path dir = fs::path(dagger.iterations.front().model_path).parent_path();
  auto db_of = [&](const fs::path& d, int n) {
    return (d / ("iteration-" + std::to_string(n) + ".db")).string();
  };
  std::int64_t labelled = 0;
  for (const auto& it : dagger.iterations) {
    ASSERT_TRUE(rows.count(std::to_string(it.iteration))) << it.iteration << "\n" << section;
    expect_iteration_row(rows.at(std::to_string(it.iteration)), it, db_of(dir, it.iteration), true);
    labelled += static_cast<std::int64_t>(
        sql(db_of(dir, it.iteration), "SELECT COUNT(*) FROM labels WHERE source = 'expert'"));
  }
  const std::string validation = (dir / "validation.db").string();
  ASSERT_TRUE(rows.count("validation")) << section;
  expect_iteration_row(rows.at("validation"), dagger.validation, validation, false);

  // policy selection: pi_n on iteration n + 1's recording, the last one on the validation flights
  std::vector<double> scores;
  for (std::size_t n = 1; n < dagger.iterations.size(); ++n)
    scores.push_back(recorded_imitation(db_of(dir, static_cast<int>(n) + 1)));
  scores.push_back(recorded_imitation(validation));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(section, m,
                                std::regex(R"(flew itself\): (.*); returned: policy-([0-9]+)\.)")))
      << section;
  const std::string listed = m[1];
  const int returned = std::stoi(m[2]);
  std::vector<double> printed;
  const std::regex score(R"(policy-([0-9]+) ([0-9.]+))");
  for (auto i = std::sregex_iterator(listed.begin(), listed.end(), score);
       i != std::sregex_iterator(); ++i) {
    EXPECT_EQ(std::stoi((*i)[1]), static_cast<int>(printed.size()) + 1);
    printed.push_back(std::stod((*i)[2]));
  }
  ASSERT_EQ(printed.size(), scores.size()) << listed;
  for (std::size_t n = 0; n < scores.size(); ++n)
    EXPECT_NEAR(printed[n], scores[n], 5e-5 + 1e-12) << "policy-" << n + 1;
  const auto best = std::min_element(scores.begin(), scores.end()) - scores.begin() + 1;
  EXPECT_EQ(returned, best);
  // labelled frames of both runs, counted in their recordings
  const std::string cloning_db =
      db_of(fs::path(cloning.iterations.front().model_path).parent_path(), 1);
  const auto cloned = static_cast<std::int64_t>(
      sql(cloning_db, "SELECT COUNT(*) FROM labels WHERE source = 'expert'"));
  EXPECT_NE(section.find("Behaviour cloning used " + std::to_string(cloned) +
                         " expert frames (DAgger: " + std::to_string(labelled) + ")"),
            std::string::npos)
      << section;
}

// Every number of the report's tables against what the runs flew, recorded and trained.
void expect_the_numbers_of_its_runs(const std::string& md, const ReproduceResult& result) {
  const ExperimentResult& ex = result.experiments.front();

  EXPECT_NE(md.find("## park (" + ex.world + ", 1.00 m/s, 160x120)"), std::string::npos) << md;
  expect_dagger_table(testing::report_section(md, "### DAgger iterations"), ex.dagger, ex.cloning);
  const std::string tests = testing::report_section(md, "### Test flights: ");
  ASSERT_FALSE(tests.empty()) << md;
  expect_test_table(tests, ex.test);
  EXPECT_TRUE(testing::report_section(md, "### Test flights: ", 1).empty());  // one test world

  // the ablation: each change relative to the full model's held-out loss
  const auto ablation = testing::table_rows(testing::report_section(md, "## Feature ablation"));
  ASSERT_EQ(result.ablation.size(), 5u);
  const double none = result.ablation.front().heldout_mse;
  for (const auto& r : result.ablation) {
    SCOPED_TRACE(r.removed);
    ASSERT_TRUE(ablation.count(r.removed));
    const auto& row = ablation.at(r.removed);
    expect_printed(row[1], r.heldout_mse, 5, "held-out");
    if (r.removed == "none") {
      EXPECT_EQ(row[2], "-");
    } else {
      ASSERT_EQ(row[2].back(), '%');
      expect_printed(row[2].substr(0, row[2].size() - 1), 100.0 * (r.heldout_mse / none - 1.0), 1,
                     "change");
    }
  }
}

// One small run (its DAgger, tests and ablation take the most of this file's time) and its report:
// every table and figure, and every number in them.
TEST(Report, SmallRunProducesEveryTableAndFigureWithTheNumbersOfItsRuns) {
  TempDir dir("report");
  const ReproduceResult result = small_run(dir);
  ASSERT_EQ(result.ablation.size(), 5u);
  write_report(result, result.options.out_dir);
  const std::string md_path = dir.path("report/report.md");
  ASSERT_TRUE(fs::exists(md_path));
  const std::string md = slurp(md_path);
  {
    SCOPED_TRACE("every table and figure");
    expect_every_table_and_figure(md, dir.path("report"));
  }
  SCOPED_TRACE("the numbers of its runs");
  expect_the_numbers_of_its_runs(md, result);
}

// Test-flight results made up so that some intervals overlap and some do not, both ways.
EvaluationResult made_up(const std::string& pilot, double distance_m, int failures) {
  EvaluationResult r;
  r.pilot = pilot;
  r.world = "report-forest";
  r.totals.flights = 1;
  r.totals.distance_m = distance_m;
  r.totals.failures[static_cast<int>(FailureType::large_tree)] = failures;
  r.failure_types.assign(static_cast<std::size_t>(failures), FailureType::large_tree);
  FlightResult f;
  f.distance_m = distance_m;
  f.collisions.resize(static_cast<std::size_t>(failures));
  f.labelled = pilot == "expert" ? 0 : 100;
  f.imitation_sse = 0.01 * failures * f.labelled;
  r.flights.push_back(f);
  r.per_flight.push_back(r.totals);
  r.imitation_mse = f.labelled ? f.imitation_sse / f.labelled : std::nan("");
  return r;
}

// "the intervals overlap" appears exactly for the pilots whose interval overlaps DAgger's, and
// otherwise the sentence says which way the intervals lie.
TEST(Report, RankingSentenceFollowsTheIntervals) {
  // the closed forms: one failure, and none (D / 3.69)
  EXPECT_NEAR(testing::gamma_quantile(1, 0.025), -std::log(0.975), 1e-12);
  EXPECT_NEAR(testing::gamma_quantile(1, 0.975), -std::log(0.025), 1e-12);
  // metrics.hpp's example: 10 failures in 360 m give [20, 75] m per failure
  const auto ten = testing::poisson_interval(360.0, 10);
  EXPECT_NEAR(ten.low_m, 20.0, 0.5);
  EXPECT_NEAR(ten.high_m, 75.0, 0.5);

  TempDir dir("report_ranking");
  const std::string world_file = dir.path("world.yaml");
  testing::write_text(world_file, testing::forest_yaml(0.15, "report-forest"));
  ReproduceResult result;
  result.options.out_dir = dir.path("report");
  ExperimentResult ex;
  ex.name = "park";
  ex.world = world_file;
  ex.second_world = world_file;
  ex.speed_mps = 1.0;
  // DAgger 2 in 400 m: cloning (4) and flow balance (none in 100 m) overlap it; straight (40)
  // does not, DAgger flies farther
  ex.test = {made_up("dagger", 400, 2), made_up("cloning", 400, 4), made_up("expert", 400, 0),
             made_up("flow-balance", 100, 0), made_up("straight", 400, 40)};
  // DAgger 40 in 400 m: cloning (1 in 400 m) does not overlap it, DAgger flies less far
  ex.test_second = {made_up("dagger", 400, 40), made_up("cloning", 400, 1),
                    made_up("expert", 400, 0), made_up("flow-balance", 400, 30),
                    made_up("straight", 400, 60)};
  result.experiments.push_back(ex);
  write_report(result, result.options.out_dir);
  const std::string md = slurp(dir.path("report/report.md"));

  int overlapping = 0, apart = 0, farther = 0, less_far = 0;
  for (int table = 0; table < 2; ++table) {
    const auto& rs = table == 0 ? ex.test : ex.test_second;
    const std::string section = testing::report_section(md, "### Test flights: ", table);
    ASSERT_FALSE(section.empty()) << md;
    expect_test_table(section, rs);
    const auto& d = rs[0].totals;
    const auto dagger = testing::poisson_interval(d.distance_m, d.failure_count());
    for (const char* other : {"cloning", "flow-balance", "straight"}) {
      const auto& t = pilot_result(rs, other).totals;
      const auto o = testing::poisson_interval(t.distance_m, t.failure_count());
      const std::string overlap_sentence = std::string("DAgger against ") + other +
                                           ": the intervals overlap, this test does not rank them.";
      EXPECT_EQ(section.find(overlap_sentence) != std::string::npos, dagger.overlaps(o))
          << other << " in table " << table << "\n"
          << section;
      overlapping += dagger.overlaps(o);
      apart += !dagger.overlaps(o);
      farther += !dagger.overlaps(o) && dagger.value_m > o.value_m;
      less_far += !dagger.overlaps(o) && dagger.value_m < o.value_m;
    }
  }
  // the made-up results cover every case
  EXPECT_GE(overlapping, 2);
  EXPECT_GE(apart, 2);
  EXPECT_GE(farther, 1);
  EXPECT_GE(less_far, 1);
}

}  // namespace
}  // namespace forestpilot
