// Tests src/forestpilot/learning/trainer.cpp.
#include "forestpilot/learning/trainer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"
#include "test_data.hpp"

// OpenBLAS's own setting, which a caller (or another library) may change at any time
extern "C" void openblas_set_num_threads(int threads);

namespace forestpilot {
namespace {

// flights of `per_flight` samples each, from one linear teacher
TrainingResult train(int flights, int per_flight, TrainerOptions options = {}) {
  const auto data = testing::make_samples(flights * per_flight, 15, 21, 0.3);
  std::vector<FlightInfo> info;
  for (int f = 0; f < flights; ++f) info.push_back({"flight" + std::to_string(f), per_flight});
  RidgeTrainer trainer(testing::small_layout(), info, options);
  for (int i = 0; i < flights * per_flight; ++i) {
    const Eigen::VectorXf row = data.x.row(i).transpose();
    trainer.add(i / per_flight, {row.data(), 15}, data.y[i]);
  }
  return trainer.finish();
}

TEST(RidgeTrainer, ChoosesLambdaOnHeldOutFlightsAndRefitsOnAll) {
  const TrainingResult r = train(10, 60);
  EXPECT_EQ(r.summary.samples, 600);
  EXPECT_EQ(r.summary.heldout_flights, 2);  // flights 4 and 9
  EXPECT_EQ(r.summary.heldout_samples, 120);
  EXPECT_TRUE(r.summary.lambda_chosen);
  ASSERT_GE(r.summary.trials.size(), 5u);  // >= 3 decades and 2 refinements
  ASSERT_LE(r.summary.trials.size(), 11u);
  // the chosen lambda's error is the reported one, within 0.01% of the best tried
  double best = std::numeric_limits<double>::infinity(), chosen = -1;
  for (const auto& t : r.summary.trials) {
    best = std::min(best, t.heldout_mse);
    if (t.lambda == r.summary.lambda) chosen = t.heldout_mse;
  }
  EXPECT_EQ(r.summary.heldout_mse, chosen);
  EXPECT_LE(chosen, best * (1 + 1e-4));
  // the held-out error is near the label noise (0.3^2), far below the label variance
  EXPECT_LT(r.summary.heldout_mse, 0.15);
  EXPECT_EQ(r.model.training.samples, 600);
  EXPECT_EQ(r.model.lambda, r.summary.lambda);
}

TEST(RidgeTrainer, OneFlightFallsBackToContiguousBlocks) {
  const TrainingResult r = train(1, 500);
  EXPECT_EQ(r.summary.heldout_samples, 100);  // blocks 4 and 9 of 10
  EXPECT_NE(r.summary.split_rule.find("one flight"), std::string::npos);
  EXPECT_TRUE(r.summary.lambda_chosen);
}

TEST(RidgeTrainer, FewerSamplesThanFeaturesStillTrains) {
  // 8 flights of 2 samples: 14 training samples for 15 features
  const TrainingResult r = train(8, 2);
  EXPECT_TRUE(r.summary.lambda_chosen);
  EXPECT_GT(r.model.lambda, 0.0);
  EXPECT_TRUE(r.model.weights.allFinite());
}

TEST(RidgeTrainer, FixedLambdaIsKeptAndStillReportsHeldOutError) {
  TrainerOptions options;
  options.lambda = 12.5;
  const TrainingResult r = train(5, 40, options);
  EXPECT_EQ(r.model.lambda, 12.5);
  EXPECT_FALSE(r.summary.lambda_chosen);
  EXPECT_FALSE(std::isnan(r.summary.heldout_mse));
}

TEST(RidgeTrainer, SameDataGivesTheSameModelFile) {
  EXPECT_EQ(train(6, 30).model.to_json().dump(), train(6, 30).model.to_json().dump());
}

TEST(RidgeTrainer, ResultsDoNotDependOnTheBlasThreadCountTheCallerSet) {
  // large enough for OpenBLAS to split its products over threads
  const FeatureLayout layout(4, 3, {{"a", 20, true}, {"b", 5, true}, {"c", 3, false}});
  const auto data = testing::make_samples(3000, layout.dim(), 31, 0.3);
  auto model_json = [&](int threads) {
    openblas_set_num_threads(threads);
    std::vector<FlightInfo> info;
    for (int f = 0; f < 6; ++f) info.push_back({"f" + std::to_string(f), 500});
    RidgeTrainer trainer(layout, info);
    for (int i = 0; i < 3000; ++i) {
      const Eigen::VectorXf row = data.x.row(i).transpose();
      trainer.add(i / 500, {row.data(), static_cast<std::size_t>(layout.dim())}, data.y[i]);
    }
    return trainer.finish().model.to_json().dump();
  };
  EXPECT_EQ(model_json(1), model_json(2));
}

TEST(RidgeTrainer, BadInputIsAClearError) {
  RidgeTrainer empty(testing::small_layout(), {{"f0", 10}, {"f1", 10}});
  EXPECT_THROW(empty.finish(), Error);
  RidgeTrainer trainer(testing::small_layout(), {{"f0", 10}, {"f1", 10}});
  std::vector<float> x(15, 1.0f);
  x[11] = std::numeric_limits<float>::quiet_NaN();
  try {
    trainer.add(0, x, 0.0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b[1]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(trainer.add(0, std::vector<float>(14, 0.0f), 0.0), Error);
  TrainerOptions bad;
  bad.heldout_fraction = 0.0;
  std::string why;
  EXPECT_FALSE(bad.is_valid(&why));
  EXPECT_NE(why.find("heldout_fraction"), std::string::npos);
}

}  // namespace
}  // namespace forestpilot
