// Tests apps/train_command.cpp: `forestpilot train` on a recording made by `fly` and on a CSV
// file, what the model file says it was trained on, and the errors.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "../dagger/query.hpp"
#include "../dagger/test_worlds.hpp"
#include "command_runner.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/learning/linear_model.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::run_forestpilot;

// The frames of a recording that carry a label of `source`, counted by SQL.
std::int64_t labelled_frames(const std::string& db, const std::string& source) {
  const auto row = testing::query_row(
      db,
      "SELECT COUNT(*) FROM frames f JOIN labels l ON l.segment_id = f.segment_id AND "
      "l.frame_index = f.frame_index WHERE l.source = '" +
          source + "'");
  return row.empty() ? -1 : static_cast<std::int64_t>(row[0]);
}

void sql_exec(const std::string& db, const std::string& sql) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK) << db;
  char* error = nullptr;
  const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << (error ? error : "") << "\n" << sql;
  sqlite3_free(error);
  sqlite3_close(h);
}

class TrainCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<testing::TempDir>("train_command");
    world_ = path("tiny.yaml");
    testing::write_text(world_, testing::forest_yaml(0.1, "tiny-forest"));
  }
  std::string path(const std::string& name) const { return dir_->path(name); }
  // Two short expert flights recorded by `fly` on the 5x3 grid.
  std::string record() {
    const std::string db = path("flight.db");
    const auto r =
        run_forestpilot("fly --world " + world_ +
                        " --grid 5x3 --pilot expert --distance 6 --flights 2 --out " + db);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return db;
  }
  std::unique_ptr<testing::TempDir> dir_;
  std::string world_;
};

TEST_F(TrainCommand, TrainsOnARecordingWithItsCameraAndEveryLabelledFrame) {
  const std::string db = record();
  const std::string model = path("m.json");
  const auto r = run_forestpilot("train --data " + db + " --out " + model + " --lambda 100 -q");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("trained " + model + " (5x3 windows"), std::string::npos) << r.output;

  const FeatureLayout layout = FeatureLayout::paper(5, 3);
  const LinearModel m = LinearModel::load(model, &layout);  // throws on another layout
  EXPECT_EQ(m.lambda, 100.0);
  // the camera of the world the recording was flown in
  const sim::World world = sim::World::load(world_, 1);
  const auto& camera = world.params().camera;
  ASSERT_TRUE(m.camera.has_value());
  EXPECT_EQ(m.camera->width, camera.width);
  EXPECT_EQ(m.camera->height, camera.height);
  EXPECT_DOUBLE_EQ(m.camera->rate_hz, camera.rate_hz);
  EXPECT_DOUBLE_EQ(m.camera->hfov_deg, camera.hfov_deg);
  // every frame the expert labelled, from both flights
  const std::int64_t labelled = labelled_frames(db, "expert");
  EXPECT_GE(labelled, 100);  // 12 m at 1 m/s and 10 Hz
  EXPECT_EQ(m.training.samples, labelled);
  EXPECT_EQ(m.training.flights, 2);
  ASSERT_EQ(m.training.sources.size(), 1u);
  EXPECT_EQ(m.training.sources[0], db);
  EXPECT_NE(r.output.find(std::to_string(labelled) + " samples from 2 flight(s)"),
            std::string::npos)
      << r.output;
}

// The lambda chosen on the training flights of a small recording can leave the system of all its
// frames singular in floating point: the refit raises lambda until it solves, and says so.
TEST_F(TrainCommand, TheAutomaticLambdaAlwaysGivesAModel) {
  testing::write_text(world_, testing::forest_yaml(0.15, "tiny-forest"));
  const std::string db = path("small.db");
  const auto f = run_forestpilot("fly --world " + world_ +
                                 " --grid 5x3 --pilot expert --distance 8 --flights 2 --out " + db);
  ASSERT_EQ(f.exit_code, 0) << f.output;
  const std::string model = path("auto.json");
  const auto r = run_forestpilot("train --data " + db + " --out " + model);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const FeatureLayout layout = FeatureLayout::paper(5, 3);
  const LinearModel m = LinearModel::load(model, &layout);
  EXPECT_GT(m.lambda, 0.0);
  EXPECT_TRUE(std::isfinite(m.bias));
}

TEST_F(TrainCommand, LabelSourceChoosesWhoseLabelsItLearns) {
  const std::string db = record();
  // no person has labelled the recording yet
  const auto none =
      run_forestpilot("train --data " + db + " --out " + path("h.json") + " --label-source human");
  EXPECT_EQ(none.exit_code, 2) << none.output;
  EXPECT_NE(none.output.find("'human'"), std::string::npos) << none.output;
  EXPECT_FALSE(fs::exists(path("h.json")));

  // a person labels the first 30 frames of each flight (the opposite of the expert, say)
  sql_exec(db,
           "INSERT INTO labels (segment_id, frame_index, source, value, labeller) "
           "SELECT f.segment_id, f.frame_index, 'human', -l.value, 'alice' FROM frames f "
           "JOIN labels l ON l.segment_id = f.segment_id AND l.frame_index = f.frame_index "
           "AND l.source = 'expert' WHERE f.frame_index < 30");
  const std::int64_t human = labelled_frames(db, "human");
  ASSERT_GT(human, 0);
  ASSERT_LT(human, labelled_frames(db, "expert"));
  const auto r = run_forestpilot("train --data " + db + " --out " + path("h.json") +
                                 " --label-source human --lambda 100 -q");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const LinearModel m = LinearModel::load(path("h.json"));
  EXPECT_EQ(m.training.samples, human);
}

TEST_F(TrainCommand, ARecordingOfAnotherGridIsAnErrorNamingFileAndGrid) {
  const std::string db = record();
  const auto other = run_forestpilot("train --data " + db + " --grid 4x2 --out " + path("m.json"));
  EXPECT_EQ(other.exit_code, 2) << other.output;
  EXPECT_NE(other.output.find(db), std::string::npos) << other.output;
  EXPECT_NE(other.output.find("4x2"), std::string::npos) << other.output;
  EXPECT_NE(other.output.find("--grid"), std::string::npos) << other.output;
  const auto junk = run_forestpilot("train --data " + db + " --grid 5by3 --out " + path("m.json"));
  EXPECT_EQ(junk.exit_code, 2) << junk.output;
  EXPECT_NE(junk.output.find("--grid '5by3'"), std::string::npos) << junk.output;
  EXPECT_FALSE(fs::exists(path("m.json")));
  // the grid it was recorded with is accepted
  const auto same =
      run_forestpilot("train --data " + db + " --grid 5x3 --lambda 100 -q --out " + path("m.json"));
  EXPECT_EQ(same.exit_code, 0) << same.output;
}

// --learner boosted: a tree ensemble with the recording's layout and camera, which `fly` flies.
TEST_F(TrainCommand, TrainsTheBoostedLearnerOnARecordingAndItsTreesFly) {
  const std::string db = record();
  const std::string model = path("trees.json");
  const auto r = run_forestpilot("train --data " + db + " --out " + model +
                                 " --learner boosted --learner-options '{\"rounds\": 10}' -q");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("trained " + model + " (5x3 windows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("boosted trees: "), std::string::npos) << r.output;
  const auto policy = load_policy(model);
  EXPECT_EQ(policy->info().format, "forestpilot-tree-ensemble");
  EXPECT_EQ(policy->info().layout.dim(), FeatureLayout::paper(5, 3).dim());
  ASSERT_TRUE(policy->info().camera.has_value());
  EXPECT_EQ(policy->info().camera->width, sim::World::load(world_, 1).params().camera.width);
  const auto fly = run_forestpilot("fly --world " + world_ + " --grid 5x3 --policy " + model +
                                   " --distance 4 --out " + path("flown.db"));
  EXPECT_EQ(fly.exit_code, 0) << fly.output;

  const auto lambda = run_forestpilot("train --data " + db + " --out " + path("x.json") +
                                      " --learner boosted --lambda 3");
  EXPECT_EQ(lambda.exit_code, 2) << lambda.output;
  EXPECT_NE(lambda.output.find("--lambda is ridge's"), std::string::npos) << lambda.output;
  testing::write_text(path("f.csv"), "label\n0\n");
  const auto csv = run_forestpilot("train --csv " + path("f.csv") + " --out " + path("x.json") +
                                   " --learner boosted");
  EXPECT_EQ(csv.exit_code, 2) << csv.output;
  EXPECT_NE(csv.output.find("only the ridge learner trains on a CSV file"), std::string::npos)
      << csv.output;
  EXPECT_FALSE(fs::exists(path("x.json")));
}

TEST_F(TrainCommand, MissingFilesAndMissingDataAreErrorsNamingThem) {
  const std::string model = path("m.json");
  const auto db = run_forestpilot("train --data " + path("nope.db") + " --out " + model);
  EXPECT_EQ(db.exit_code, 2) << db.output;
  EXPECT_NE(db.output.find("nope.db"), std::string::npos) << db.output;
  EXPECT_NE(db.output.find("--data"), std::string::npos) << db.output;
  const auto csv = run_forestpilot("train --csv " + path("nope.csv") + " --out " + model);
  EXPECT_EQ(csv.exit_code, 2) << csv.output;
  EXPECT_NE(csv.output.find("nope.csv"), std::string::npos) << csv.output;
  EXPECT_NE(csv.output.find("--csv"), std::string::npos) << csv.output;
  const auto neither = run_forestpilot("train --out " + model);
  EXPECT_EQ(neither.exit_code, 2) << neither.output;
  EXPECT_NE(neither.output.find("--data"), std::string::npos) << neither.output;
  EXPECT_NE(neither.output.find("--csv"), std::string::npos) << neither.output;
  // a file that is not a recording
  testing::write_text(path("junk.db"), "not a database");
  const auto junk = run_forestpilot("train --data " + path("junk.db") + " --out " + model);
  EXPECT_EQ(junk.exit_code, 2) << junk.output;
  EXPECT_NE(junk.output.find("junk.db"), std::string::npos) << junk.output;
  EXPECT_FALSE(fs::exists(model));
}

// The CSV columns of the paper's layout over nx x ny windows, named as docs/recordings.md says:
// group[i], i counting within the group over all windows, in layout order.
std::vector<std::string> csv_columns(int nx, int ny) {
  const std::pair<std::string, int> visual[] = {
      {"radon", 30}, {"structure_tensor", 15}, {"laws", 8}, {"flow", 5}};
  const std::pair<std::string, int> flight[] = {
      {"command_history", 7}, {"drift", 1}, {"yaw_deviation", 1}};
  std::vector<std::string> out;
  auto add = [&](const std::string& name, int index) {
    std::ostringstream os;
    os << name << "[" << index << "]";
    out.push_back(os.str());
  };
  std::map<std::string, int> next;
  for (int w = 0; w < nx * ny; ++w)
    for (const auto& [name, size] : visual)
      for (int j = 0; j < size; ++j) add(name, next[name]++);
  for (const auto& [name, size] : flight)
    for (int j = 0; j < size; ++j) add(name, j);
  return out;
}

// The labels are a known linear function of two features: the model learns it.
TEST_F(TrainCommand, TrainsOnACsvAndLearnsTheLinearRuleInIt) {
  const auto columns = csv_columns(2, 1);
  ASSERT_EQ(columns.size(), 125u);
  auto rule = [](const std::vector<float>& x) { return 0.5 * x[0] - 0.3 * x[40] + 0.1; };
  Rng rng(7, "csv");
  auto row = [&] {
    std::vector<float> x(columns.size());
    for (auto& v : x) v = static_cast<float>(rng.uniform(-1.0, 1.0));
    return x;
  };
  const std::string csv = path("features.csv");
  {
    std::ofstream out(csv);
    for (const auto& c : columns) out << c << ",";
    out << "flight,label\n";
    for (int k = 0; k < 300; ++k) {
      const auto x = row();
      for (float v : x) out << v << ",";
      out << k / 100 << "," << rule(x) << "\n";
    }
  }
  const std::string model = path("csv.json");
  const auto r =
      run_forestpilot("train --csv " + csv + " --grid 2x1 --lambda 0.001 -q --out " + model);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const FeatureLayout layout = FeatureLayout::paper(2, 1);
  const LinearModel m = LinearModel::load(model, &layout);
  EXPECT_EQ(m.training.samples, 300);
  EXPECT_EQ(m.training.flights, 3);
  EXPECT_FALSE(m.camera.has_value());  // a CSV does not say
  for (int k = 0; k < 20; ++k) {
    const auto x = row();
    EXPECT_NEAR(m.predict_normalized(x), rule(x), 0.02) << "new row " << k;
  }

  // the header does not fit the default 15x7 grid, nor a 3x1 one
  for (const std::string grid : {"", " --grid 3x1"}) {
    const auto wrong = run_forestpilot("train --csv " + csv + grid + " --out " + path("w.json"));
    EXPECT_EQ(wrong.exit_code, 2) << grid << ": " << wrong.output;
    EXPECT_NE(wrong.output.find(csv), std::string::npos) << wrong.output;
    EXPECT_NE(wrong.output.find("grid"), std::string::npos) << wrong.output;
    EXPECT_FALSE(fs::exists(path("w.json")));
  }
}

}  // namespace
}  // namespace forestpilot
