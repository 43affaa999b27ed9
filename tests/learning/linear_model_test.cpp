// Tests src/forestpilot/learning/linear_model.cpp.
#include "forestpilot/learning/linear_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "test_data.hpp"

namespace forestpilot {
namespace {

LinearModel random_model(std::uint64_t seed) {
  const FeatureLayout layout = testing::small_layout();
  Rng rng(seed, "model");
  LinearModel m{layout, {}, Eigen::VectorXd(15), rng.normal(), 3.5, {}, {}};
  m.normalization.mean = Eigen::VectorXd(15);
  m.normalization.scale = Eigen::VectorXd(15);
  for (int i = 0; i < 15; ++i) {
    m.normalization.mean[i] = rng.uniform(-10, 10);
    m.normalization.scale[i] = i == 4 ? 0.0 : std::exp(rng.uniform(-2, 2));
    m.weights[i] = i == 4 ? 0.0 : rng.normal();
  }
  m.training.sources = {"a.db", "b.db"};
  m.training.samples = 1234;
  m.training.iterations = {1, 2};
  m.training.heldout_mse = std::nan("");
  m.training.train_mse = 0.25;
  return m;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("forestpilot_model_test_" +
           std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" + name))
      .string();
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(LinearPolicy, FoldedNormalizationPredictsTheSameNumbers) {
  const LinearModel m = random_model(1);
  const LinearPolicy policy(m);
  const auto data = testing::make_samples(50, 15, 2);
  for (int i = 0; i < 50; ++i) {
    const Eigen::VectorXf row = data.x.row(i).transpose();
    const std::span<const float> x(row.data(), 15);
    const double reference = m.predict_normalized(x);
    EXPECT_NEAR(policy.predict_raw(x), reference, 1e-9 * (1 + std::abs(reference)));
    EXPECT_EQ(policy.predict(x), std::clamp(policy.predict_raw(x), -1.0, 1.0));
  }
}

TEST(LinearModel, FileRoundTripPredictsTheSameBits) {
  const LinearModel m = random_model(3);
  const std::string path = temp_path("roundtrip.json");
  m.save(path);
  const FeatureLayout layout = testing::small_layout();
  const LinearModel back = LinearModel::load(path, &layout);
  EXPECT_EQ(back.weights, m.weights);
  EXPECT_EQ(back.normalization.mean, m.normalization.mean);
  EXPECT_EQ(back.bias, m.bias);
  EXPECT_EQ(back.lambda, m.lambda);
  EXPECT_EQ(back.training.sources, m.training.sources);
  EXPECT_EQ(back.training.iterations, m.training.iterations);
  EXPECT_TRUE(std::isnan(back.training.heldout_mse));
  const std::vector<float> x(15, 1.5f);
  EXPECT_EQ(LinearPolicy(back).predict_raw(x), LinearPolicy(m).predict_raw(x));
  // saving again gives the same bytes (reproducible files)
  const std::string path2 = temp_path("roundtrip2.json");
  back.save(path2);
  EXPECT_EQ(read_text(path), read_text(path2));
  std::filesystem::remove(path);
  std::filesystem::remove(path2);
}

TEST(LinearModel, LayoutMismatchIsAClearErrorNamingTheFile) {
  const std::string path = temp_path("mismatch.json");
  random_model(4).save(path);
  const FeatureLayout paper = FeatureLayout::paper();
  try {
    LinearModel::load(path, &paper);
    FAIL() << "a model for another layout loaded";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("6099"), std::string::npos) << msg;
    EXPECT_NE(msg.find("retrain"), std::string::npos) << msg;
  }
  std::filesystem::remove(path);
}

TEST(LinearModel, RejectsNonFiniteWeightsAndWrongDimensions) {
  nlohmann::json j = random_model(5).to_json();
  nlohmann::json nan_weight = j;
  nan_weight["weights"][3] = nullptr;  // how a NaN ends up in JSON
  EXPECT_THROW(LinearModel::from_json(nan_weight, "m.json"), Error);
  nlohmann::json short_weights = j;
  short_weights["weights"].erase(0);
  try {
    LinearModel::from_json(short_weights, "m.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("14 values"), std::string::npos) << e.what();
  }
  nlohmann::json not_a_model = {{"hello", 1}};
  EXPECT_THROW(LinearModel::from_json(not_a_model, "m.json"), Error);
  nlohmann::json future = j;
  future["version"] = 99;
  EXPECT_THROW(LinearModel::from_json(future, "m.json"), Error);
  EXPECT_NO_THROW(LinearModel::from_json(j, "m.json"));
}

TEST(LinearModel, MissingFileIsAClearError) {
  EXPECT_THROW(LinearModel::load("/nonexistent/model.json"), Error);
}

}  // namespace
}  // namespace forestpilot
