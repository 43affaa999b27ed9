// Tests src/forestpilot/learning/trainer.cpp.
#include "forestpilot/learning/trainer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"
#include "test_data.hpp"

// OpenBLAS's own setting, which a caller (or another library) may change at any time
extern "C" void openblas_set_num_threads(int threads);

namespace forestpilot {
namespace {

// `count` flights named prefix0, prefix1, ... of `per_flight` samples each
std::vector<FlightInfo> flight_infos(int count, int per_flight, const char* prefix = "flight") {
  std::vector<FlightInfo> info;
  for (int f = 0; f < count; ++f) {
    std::string name = prefix;
    name += std::to_string(f);
    info.push_back({name, per_flight});
  }
  return info;
}

// flights of `per_flight` samples each, from one linear teacher
TrainingResult train(int flights, int per_flight, TrainerOptions options = {}) {
  const auto data = testing::make_samples(flights * per_flight, 15, 21, 0.3);
  RidgeTrainer trainer(testing::small_layout(), flight_infos(flights, per_flight), options);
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
  // every decade of the grid, largest first, then e +- 0.5 around the best
  ASSERT_EQ(r.summary.trials.size(), 17u);
  const double n_train = static_cast<double>(r.summary.train_samples);
  for (int e = 2; e >= -12; --e)
    EXPECT_DOUBLE_EQ(r.summary.trials[2 - e].lambda, n_train * std::pow(10.0, e));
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

// Flights whose held-out error over lambda has two dips: features 0 and 1 (group a, |g| = 10) are
// nearly collinear (s + 0.01 t and s - 0.01 t, s and t standard normal), and the training flights'
// labels are twice the held-out flights' (2 (s + 0.5 t) against s + 0.5 t). Ridge halves a
// direction's weight where 10 lambda reaches its eigenvalue: the t direction's (~2e-4 n_train)
// at e ~ -5, leaving the held-out error of s (a local minimum), the s direction's (~2 n_train) at
// e ~ -1, leaving the smaller error of t (the global minimum).
TrainingResult train_two_dips(TrainerOptions options) {
  constexpr int kFlights = 10, kPerFlight = 60, kDim = 15;
  Rng rng(7, "two-dips");
  RidgeTrainer trainer(testing::small_layout(), flight_infos(kFlights, kPerFlight), options);
  std::vector<float> x(kDim);
  for (int i = 0; i < kFlights * kPerFlight; ++i) {
    const int flight = i / kPerFlight;
    const double s = rng.normal(), t = rng.normal();
    x[0] = static_cast<float>(s + 0.01 * t);
    x[1] = static_cast<float>(s - 0.01 * t);
    for (int j = 2; j < kDim; ++j) x[j] = static_cast<float>(rng.normal());
    const double teacher = s + 0.5 * t;
    const bool held_out = (flight + 1) % 5 == 0;  // the trainer's default split
    trainer.add(flight, x, (held_out ? 1.0 : 2.0) * teacher + rng.normal(0.0, 0.01));
  }
  return trainer.finish();
}

TEST(RidgeTrainer, FindsTheBestDecadeWhenTheHeldOutErrorHasTwoDips) {
  // the held-out error of every decade of the grid, each from a fit at that fixed lambda
  const std::int64_t n_train = train_two_dips({}).summary.train_samples;
  std::vector<double> curve;
  for (int e = -12; e <= 2; ++e) {
    TrainerOptions fixed;
    fixed.lambda = static_cast<double>(n_train) * std::pow(10.0, e);
    curve.push_back(train_two_dips(fixed).summary.heldout_mse);
  }
  std::ostringstream shown;  // for the failure messages
  for (int e = -12; e <= 2; ++e) shown << " e = " << e << ": " << curve[e + 12];
  const auto best = std::min_element(curve.begin(), curve.end());
  const int best_e = -12 + static_cast<int>(best - curve.begin());
  // the construction: a local minimum at a small lambda, worse decades, then the global minimum
  int local_minima = 0;
  for (std::size_t i = 1; i + 1 < curve.size(); ++i)
    local_minima += curve[i] < curve[i - 1] && curve[i] < curve[i + 1] ? 1 : 0;
  ASSERT_EQ(local_minima, 2) << shown.str();
  ASSERT_GT(best_e, -3) << shown.str();

  const TrainingResult r = train_two_dips({});
  EXPECT_TRUE(r.summary.lambda_chosen);
  EXPECT_LE(r.summary.heldout_mse, *best * (1 + 1e-4))
      << "chosen lambda " << r.summary.lambda << ";" << shown.str();
  const double chosen_e = std::log10(r.summary.lambda / static_cast<double>(n_train));
  EXPECT_NEAR(chosen_e, best_e, 0.5 + 1e-9);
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
    RidgeTrainer trainer(layout, flight_infos(6, 500, "f"));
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
  EXPECT_EQ(bad.is_valid().message(), "heldout_fraction must be in (0, 0.5] (got 0)");
  bad = {};
  bad.statistics.batch_size = 0;  // the nested struct's field, with its path
  EXPECT_EQ(bad.is_valid().message(), "statistics.batch_size must be at least 1 (got 0)");
}

}  // namespace
}  // namespace forestpilot
