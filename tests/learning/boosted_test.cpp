// The boosted learner (gradient-boosted trees through XGBoost) and its tree ensemble file.
#include <gtest/gtest.h>
#include <xgboost/c_api.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/learning/boosted_learner.hpp"
#include "forestpilot/learning/learner.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/learning/tree_ensemble.hpp"
#include "test_data.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::small_layout;

// Labelled samples in memory, a few flights of equal length.
class MemoryDataset : public Dataset {
 public:
  MemoryDataset(FeatureLayout layout, int flights) : layout_(std::move(layout)), rows_(flights) {}
  void add(int flight, std::vector<float> x, double y) {
    rows_[flight].push_back({std::move(x), y});
  }
  const FeatureLayout& layout() const override { return layout_; }
  std::optional<CameraSpec> camera() const override { return std::nullopt; }
  std::vector<FlightInfo> flights() const override {
    std::vector<FlightInfo> f;
    for (std::size_t i = 0; i < rows_.size(); ++i)
      f.push_back({"memory#" + std::to_string(i), static_cast<std::int64_t>(rows_[i].size())});
    return f;
  }
  std::vector<std::string> sources() const override { return {"memory"}; }
  std::vector<int> iterations() const override { return {1}; }
  void for_each(const Visit& visit) const override {
    for (std::size_t f = 0; f < rows_.size(); ++f)
      for (const auto& [x, y] : rows_[f]) visit(static_cast<int>(f), x, y);
  }

 private:
  struct Row {
    std::vector<float> x;
    double y;
  };
  FeatureLayout layout_;
  std::vector<std::vector<Row>> rows_;
};

// y = 0.6 when |x0| < 0.7 and -0.6 otherwise (even in x0, so no linear map explains any of it),
// plus a little noise; the other features are noise.
MemoryDataset band_data(int per_flight, int flights, std::uint64_t seed) {
  MemoryDataset d(small_layout(), flights);
  Rng rng(seed, "boosted-test");
  for (int f = 0; f < flights; ++f)
    for (int i = 0; i < per_flight; ++i) {
      std::vector<float> x(small_layout().dim());
      for (float& v : x) v = static_cast<float>(rng.normal());
      const double y = (std::abs(x[0]) < 0.7f ? 0.6 : -0.6) + rng.normal(0.0, 0.05);
      d.add(f, std::move(x), y);
    }
  return d;
}

BoostedOptions quick(int threads = 1) {
  BoostedOptions o;
  o.rounds = 60;
  o.depth = 3;
  o.eta = 0.3;
  o.threads = threads;
  return o;
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() / ("forestpilot-boosted-" + name);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(BoostedLearner, FitsANonLinearTargetThatRidgeCannot) {
  const MemoryDataset data = band_data(300, 5, 1);
  const BoostedFit boosted = BoostedLearner(quick()).fit_model(data);
  const TrainingResult ridge = RidgeLearner().fit_model(data);
  // labels have variance 0.36; ridge explains none of it, the trees nearly all
  EXPECT_GT(ridge.summary.heldout_mse, 0.3);
  EXPECT_LT(boosted.summary.heldout_mse, 0.02);
  EXPECT_LT(boosted.summary.train_mse, 0.02);
  // the held-out choice of the tree count stops before trees only fit the noise
  const int trees = boosted.summary.details.at("trees").get<int>();
  EXPECT_GE(trees, 5);
  EXPECT_LE(trees, 60);
  EXPECT_EQ(static_cast<int>(boosted.model.trees.size()), trees);
  EXPECT_EQ(boosted.model.training.samples, 1500);
  EXPECT_EQ(boosted.model.training.heldout_flights, 1);  // one of five flights
}

TEST(BoostedLearner, StopsGrowingWhenTheHeldOutErrorStopsFalling) {
  const MemoryDataset data = band_data(200, 5, 7);
  BoostedOptions o = quick();
  o.rounds = 2000;
  o.patience = 20;
  const FitSummary s = BoostedLearner(o).fit_model(data).summary;
  const int grown = s.details.at("grown_on_training_flights").get<int>();
  const int trees = s.details.at("trees").get<int>();
  EXPECT_LT(grown, 400);         // far from 2000
  EXPECT_GE(grown - trees, 20);  // it waited `patience` trees past the best
  EXPECT_LT(grown - trees, 40);  // and checks every 10 trees
  o.patience = 0;                // never stop early
  o.rounds = 100;
  EXPECT_EQ(BoostedLearner(o).fit_model(data).summary.details.at("grown_on_training_flights"), 100);
}

TEST(BoostedLearner, TheSameDataGiveTheSameFileWhateverTheThreadCount) {
  const MemoryDataset data = band_data(200, 5, 2);
  const fs::path a = temp_file("a.json"), b = temp_file("b.json"), c = temp_file("c.json");
  BoostedLearner(quick(1)).fit(data, a.string());
  BoostedLearner(quick(1)).fit(data, b.string());
  BoostedLearner(quick(3)).fit(data, c.string());
  const std::string first = slurp(a);
  EXPECT_TRUE(first == slurp(b)) << "two runs differ";
  EXPECT_TRUE(first == slurp(c)) << "1 and 3 threads differ";
  BoostedOptions other = quick(1);
  other.seed = 7;  // another row and column sampling
  BoostedLearner(other).fit(data, b.string());
  EXPECT_FALSE(first == slurp(b)) << "the seed changes nothing";
  if (!::testing::Test::HasFailure()) fs::remove(a), fs::remove(b), fs::remove(c);
}

TEST(BoostedLearner, ItsFileFliesThroughLoadPolicyAsTheModelPredicts) {
  const MemoryDataset data = band_data(200, 5, 3);
  const fs::path path = temp_file("policy.json");
  const FitSummary s = make_learner("boosted", quick().to_json())->fit(data, path.string());
  EXPECT_EQ(s.learner, "boosted");
  EXPECT_EQ(s.policy_path, path.string());
  const auto policy = load_policy(path.string());
  EXPECT_EQ(policy->info().format, kTreeEnsembleFormat);
  EXPECT_EQ(policy->info().layout.dim(), small_layout().dim());
  const BoostedFit fit = BoostedLearner(quick()).fit_model(data);
  double sse = 0.0;
  int n = 0;
  data.for_each([&](int, std::span<const float> x, double y) {
    const double u = policy->predict({.features = x});
    EXPECT_DOUBLE_EQ(u, std::clamp(fit.model.predict_raw(x), -1.0, 1.0));
    sse += (u - y) * (u - y);
    ++n;
  });
  EXPECT_LT(sse / n, 0.02);
  fs::remove(path);
}

// XGBoost's own prediction of a booster against the trees read from its JSON model.
TEST(TreesFromXgboost, WalkToXgboostsOwnPredictions) {
  const int n = 400, d = 6;
  Rng rng(4, "boosted-test");
  std::vector<float> x(n * d), y(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) x[i * d + j] = static_cast<float>(rng.normal());
    y[i] = static_cast<float>(std::sin(2 * x[i * d]) + x[i * d + 3] * x[i * d + 4]);
  }
  DMatrixHandle m = nullptr;
  ASSERT_EQ(XGDMatrixCreateFromMat(x.data(), n, d, std::numeric_limits<float>::quiet_NaN(), &m), 0);
  ASSERT_EQ(XGDMatrixSetFloatInfo(m, "label", y.data(), n), 0);
  BoosterHandle b = nullptr;
  ASSERT_EQ(XGBoosterCreate(&m, 1, &b), 0);
  for (const auto& [k, v] : {std::pair{"tree_method", "hist"},
                             {"max_depth", "4"},
                             {"base_score", "0.25"},
                             {"nthread", "1"},
                             {"verbosity", "0"}})
    ASSERT_EQ(XGBoosterSetParam(b, k, v), 0);
  for (int r = 0; r < 20; ++r) ASSERT_EQ(XGBoosterUpdateOneIter(b, r, m), 0);
  bst_ulong len = 0;
  const char* buf = nullptr;
  ASSERT_EQ(XGBoosterSaveModelToBuffer(b, R"({"format": "json"})", &len, &buf), 0);
  TreeEnsemble model(FeatureLayout(1, 1, {{"f", d, true}}));
  model.base = 0.25;
  model.trees = trees_from_xgboost_json(std::string_view(buf, len));
  ASSERT_EQ(model.trees.size(), 20u);
  const float* out = nullptr;
  const bst_ulong* shape = nullptr;
  bst_ulong dims = 0;
  ASSERT_EQ(
      XGBoosterPredictFromDMatrix(
          b, m,
          R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false})",
          &shape, &dims, &out),
      0);
  for (int i = 0; i < n; ++i)
    EXPECT_NEAR(model.predict_raw({x.data() + i * d, static_cast<std::size_t>(d)}), out[i], 1e-5)
        << "row " << i;
  XGBoosterFree(b);
  XGDMatrixFree(m);
}

// A model written by hand in XGBoost's JSON schema: one tree, x1 < 0.5 ? -0.25 : (x0 < -1 ? 0.5 :
// 0.125), with node 2 and its children numbered out of order and node 3 unreachable (as a
// pruning leaves them).
TEST(TreesFromXgboost, ReadsTheDocumentedSchemaAndRenumbersFromTheRoot) {
  const std::string model = R"({"learner": {"gradient_booster": {"model": {"trees": [{
      "left_children":    [1, -1, 5, -1, -1, -1, -1],
      "right_children":   [2, -1, 6, -1, -1, -1, -1],
      "split_indices":    [1, 0, 0, 0, 0, 0, 0],
      "split_conditions": [0.5, -0.25, -1.0, 9.0, 0, 0.5, 0.125],
      "split_type": [0, 0, 0, 0, 0, 0, 0]}]}}}})";
  const std::vector<RegressionTree> trees = trees_from_xgboost_json(model);
  ASSERT_EQ(trees.size(), 1u);
  const RegressionTree& t = trees[0];
  EXPECT_EQ(t.size(), 5);
  EXPECT_EQ(t.feature, (std::vector<std::int32_t>{1, -1, 0, -1, -1}));
  EXPECT_EQ(t.left, (std::vector<std::int32_t>{1, -1, 3, -1, -1}));
  const std::vector<float> low{0, 0}, high_left{-2, 1}, high_right{0, 1};
  EXPECT_FLOAT_EQ(t.leaf(low), -0.25f);
  EXPECT_FLOAT_EQ(t.leaf(high_left), 0.5f);
  EXPECT_FLOAT_EQ(t.leaf(high_right), 0.125f);
  EXPECT_FLOAT_EQ(t.leaf(std::vector<float>{0, 0.5f}), 0.125f);  // equal goes right
}

TEST(TreesFromXgboost, RejectsWhatIsNotItsSchema) {
  EXPECT_THROW(trees_from_xgboost_json("{"), Error);
  EXPECT_THROW(trees_from_xgboost_json(R"({"learner": {}})"), Error);
  // a child that points back to the root
  EXPECT_THROW(trees_from_xgboost_json(R"({"learner": {"gradient_booster": {"model": {"trees": [{
      "left_children": [1, 0], "right_children": [2, 0], "split_indices": [0, 0],
      "split_conditions": [0, 0]}]}}}})"),
               Error);
  // a categorical split
  EXPECT_THROW(trees_from_xgboost_json(R"({"learner": {"gradient_booster": {"model": {"trees": [{
      "left_children": [1, -1, -1], "right_children": [2, -1, -1], "split_indices": [0, 0, 0],
      "split_conditions": [0, 1, 2], "split_type": [1, 0, 0]}]}}}})"),
               Error);
}

std::string error_of(const fs::path& path) {
  try {
    load_policy(path.string());
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(TreeEnsembleFile, ACorruptFileIsAnErrorThatNamesIt) {
  const MemoryDataset data = band_data(100, 5, 5);
  const fs::path path = temp_file("corrupt.json");
  BoostedLearner(quick()).fit(data, path.string());
  const nlohmann::json good = nlohmann::json::parse(slurp(path));
  const auto write = [&](const nlohmann::json& j) { std::ofstream(path) << j.dump(); };

  const std::string text = slurp(path);
  std::ofstream(path) << text.substr(0, 200);  // truncated
  EXPECT_NE(error_of(path).find(path.string()), std::string::npos) << error_of(path);

  nlohmann::json j = good;
  j["trees"][0]["left"][0] = 1000;  // a child outside the tree
  write(j);
  EXPECT_NE(error_of(path).find("trees[0]: node 0 has child 1000"), std::string::npos)
      << error_of(path);

  j = good;
  j["trees"][0]["feature"][0] = small_layout().dim();  // outside the layout
  write(j);
  EXPECT_NE(error_of(path).find("outside the layout"), std::string::npos) << error_of(path);

  j = good;
  j["trees"][1]["value"].erase(0);  // arrays of different lengths
  write(j);
  EXPECT_NE(error_of(path).find("trees[1]: feature, threshold"), std::string::npos)
      << error_of(path);

  j = good;
  j["version"] = 2;
  write(j);
  EXPECT_NE(error_of(path).find("version 2 is not supported"), std::string::npos) << error_of(path);

  j = good;
  j["base"] = "0.1";
  write(j);
  EXPECT_NE(error_of(path).find("'base'"), std::string::npos) << error_of(path);
  fs::remove(path);
}

TEST(TreeEnsembleFile, ANodeReachedTwiceIsRejected) {
  TreeEnsemble m(small_layout());
  // node 0 sends both sides to node 1; node 2 is never reached
  m.trees.push_back({{0, -1, -1}, {0.f, 0.f, 0.f}, {1, -1, -1}, {1, -1, -1}, {0.f, 1.f, 2.f}});
  try {
    TreeEnsemble::from_json(m.to_json(), "hand.json");
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("hand.json: trees[0]: node 1 is reached 2 times"),
              std::string::npos)
        << e.what();
  }
}

TEST(BoostedLearner, BadOptionsAndBadDataAreErrorsThatNameThem) {
  const auto message = [](const nlohmann::json& o) {
    try {
      make_learner("boosted", o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({{"trees", 10}}).find("unknown option 'trees'"), std::string::npos);
  EXPECT_NE(message({{"depth", 0}}).find("option depth must be a number in [1, 16]"),
            std::string::npos);
  EXPECT_NE(message({{"rounds", 2.5}}).find("option rounds must be an integer"), std::string::npos);
  EXPECT_NE(message({{"eta", "fast"}}).find("option eta"), std::string::npos);
  EXPECT_NE(message(nlohmann::json::array()).find("must be a JSON object"), std::string::npos);

  MemoryDataset empty(small_layout(), 2);
  EXPECT_THROW(BoostedLearner(quick()).fit_model(empty), Error);

  MemoryDataset bad = band_data(20, 2, 6);
  std::vector<float> x(small_layout().dim(), std::numeric_limits<float>::quiet_NaN());
  bad.add(1, x, 0.0);
  try {
    BoostedLearner(quick()).fit_model(bad);
    FAIL() << "a NaN feature was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("flight 1 holds a non-finite number"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace forestpilot
