// Tests src/forestpilot/learning/ridge.cpp.
#include "forestpilot/learning/ridge.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "forestpilot/core/error.hpp"
#include "test_data.hpp"

namespace forestpilot {
namespace {

struct Fixture {
  FeatureLayout layout = testing::small_layout();
  testing::Samples data;
  SufficientStatistics stats;
  Normalization norm;
  explicit Fixture(int n, std::uint64_t seed, BatchPrecision p = BatchPrecision::kFloat64)
      : data(testing::make_samples(n, 15, seed)), stats(15, {.batch_size = 37, .precision = p}) {
    for (int i = 0; i < n; ++i) {
      const Eigen::VectorXf row = data.x.row(i).transpose();
      stats.add({row.data(), 15}, data.y[i]);
    }
    stats.flush();
    const SufficientStatistics* parts[] = {&stats};
    norm = Normalization::from_statistics(parts);
  }
  Eigen::MatrixXd z() const {
    Eigen::MatrixXd out = data.x.cast<double>();
    for (int j = 0; j < 15; ++j) out.col(j) = (out.col(j).array() - norm.mean[j]) / norm.scale[j];
    return out;
  }
  RidgeSolution solve(double lambda, const Eigen::VectorXd& penalty) {
    const SufficientStatistics* parts[] = {&stats};
    RidgeSystem system(parts, norm, penalty);
    return system.solve(lambda);
  }
};

TEST(Ridge, NormalizationHasMeanZeroVarianceOne) {
  Fixture f(400, 10);
  const Eigen::MatrixXd z = f.z();
  for (int j = 0; j < 15; ++j) {
    EXPECT_NEAR(z.col(j).mean(), 0.0, 1e-9);
    EXPECT_NEAR(z.col(j).squaredNorm() / 400, 1.0, 1e-9);
  }
}

TEST(Ridge, EqualsADirectDenseSolve) {
  Fixture f(300, 11);
  const Eigen::VectorXd pen = group_penalty(f.layout);
  EXPECT_EQ(pen[0], 10);  // group a: 5 per window x 2 windows
  EXPECT_EQ(pen[5], 2);   // group b
  EXPECT_EQ(pen[14], 3);  // group c (flight)
  const double lambda = 2.5;
  const RidgeSolution sol = f.solve(lambda, pen);

  // augmented least squares [Z 1] with an unregularized intercept
  Eigen::MatrixXd a(300, 16);
  a << f.z(), Eigen::VectorXd::Ones(300);
  Eigen::MatrixXd lhs = a.transpose() * a;
  for (int i = 0; i < 15; ++i) lhs(i, i) += lambda * pen[i];
  const Eigen::VectorXd theta = lhs.ldlt().solve(a.transpose() * f.data.y);
  EXPECT_LT((sol.weights - theta.head(15)).norm(), 1e-8 * theta.norm());
  EXPECT_NEAR(sol.bias, theta[15], 1e-8);
}

TEST(Ridge, GradientOfTheObjectiveIsZeroAtTheSolution) {
  Fixture f(250, 12, BatchPrecision::kFloat32);
  const Eigen::VectorXd pen = group_penalty(f.layout);
  const double lambda = 7.0;
  const RidgeSolution sol = f.solve(lambda, pen);
  const Eigen::MatrixXd z = f.z();
  const Eigen::VectorXd r =
      f.data.y - (z * sol.weights).array().matrix() - Eigen::VectorXd::Constant(250, sol.bias);
  // J = |r|^2 + w^T R w: dJ/dw = -2 Z^T r + 2 R w, dJ/db = -2 sum r
  const Eigen::VectorXd gw =
      -2.0 * z.transpose() * r + 2.0 * lambda * pen.cwiseProduct(sol.weights);
  const double scale =
      2.0 * z.transpose().cwiseAbs().rowwise().sum().maxCoeff() * r.cwiseAbs().maxCoeff();
  EXPECT_LT(gw.cwiseAbs().maxCoeff(), 1e-5 * scale);
  EXPECT_LT(std::abs(2.0 * r.sum()), 1e-5 * scale);
  // and the gradient of a perturbed solution is not zero (the check can fail)
  const Eigen::VectorXd w2 = sol.weights + Eigen::VectorXd::Constant(15, 1e-2);
  const Eigen::VectorXd r2 = f.data.y - z * w2 - Eigen::VectorXd::Constant(250, sol.bias);
  const Eigen::VectorXd g2 = -2.0 * z.transpose() * r2 + 2.0 * lambda * pen.cwiseProduct(w2);
  EXPECT_GT(g2.cwiseAbs().maxCoeff(), 100 * gw.cwiseAbs().maxCoeff());
}

TEST(Ridge, GroupPenaltyMakesGroupsOfDifferentSizesContributeAlike) {
  // group "big": 20 noisy copies of signal s1; group "one": one copy of s2; y = s1 + s2
  const FeatureLayout layout(1, 1, {{"big", 20, true}, {"one", 1, false}});
  Rng rng(5, "group-test");
  const int n = 2000;
  SufficientStatistics stats(21);
  std::vector<float> x(21);
  for (int i = 0; i < n; ++i) {
    const double s1 = rng.normal(), s2 = rng.normal();
    for (int k = 0; k < 20; ++k) x[k] = static_cast<float>(s1 + 0.05 * rng.normal());
    x[20] = static_cast<float>(s2);
    stats.add(x, s1 + s2);
  }
  stats.flush();
  const SufficientStatistics* parts[] = {&stats};
  const Normalization norm = Normalization::from_statistics(parts);
  const double lambda = 0.5 * n;
  auto group_weights = [&](const Eigen::VectorXd& penalty) {
    RidgeSystem system(parts, norm, penalty);
    const RidgeSolution sol = system.solve(lambda);
    return std::pair{sol.weights.head(20).sum(), sol.weights[20]};
  };
  const auto [big, one] = group_weights(group_penalty(layout));
  EXPECT_NEAR(big / one, 1.0, 0.05);
  // a plain ridge penalty (R = lambda I) favours the large group: the test can tell them apart
  const auto [big_plain, one_plain] = group_weights(Eigen::VectorXd::Ones(21));
  EXPECT_GT(big_plain / one_plain, 1.3);
}

TEST(Ridge, ConstantFeaturesGetZeroWeight) {
  const FeatureLayout layout(1, 1, {{"a", 3, true}});
  SufficientStatistics stats(3, {.batch_size = 8});
  Rng rng(6, "constant");
  for (int i = 0; i < 100; ++i) {
    const float v = static_cast<float>(rng.normal());
    const float x[3] = {v, 4.25f, static_cast<float>(rng.normal())};
    stats.add(x, 2.0 * v);
  }
  stats.flush();
  const SufficientStatistics* parts[] = {&stats};
  const Normalization norm = Normalization::from_statistics(parts);
  EXPECT_EQ(norm.scale[1], 0.0);
  EXPECT_EQ(norm.active_count(), 2);
  RidgeSystem system(parts, norm, group_penalty(layout));
  const RidgeSolution sol = system.solve(0.0);
  EXPECT_EQ(sol.weights[1], 0.0);
  EXPECT_NEAR(sol.weights[0] / norm.scale[0], 2.0, 1e-6);
}

TEST(Ridge, MeanSquaredErrorFromStatisticsMatchesDirectResiduals) {
  Fixture f(200, 13);
  const RidgeSolution sol = f.solve(1.0, group_penalty(f.layout));
  const auto other = testing::make_samples(150, 15, 14);
  SufficientStatistics held(15, {.batch_size = 10});
  double sse = 0.0;
  for (int i = 0; i < 150; ++i) {
    const Eigen::VectorXf row = other.x.row(i).transpose();
    held.add({row.data(), 15}, other.y[i]);
    double u = sol.bias;
    for (int j = 0; j < 15; ++j) u += sol.weights[j] * (row[j] - f.norm.mean[j]) / f.norm.scale[j];
    sse += (other.y[i] - u) * (other.y[i] - u);
  }
  held.flush();
  EXPECT_NEAR(mean_squared_error(held, f.norm, sol), sse / 150, 1e-6 * sse / 150);
}

TEST(Ridge, SingularSystemIsAClearError) {
  Fixture f(5, 15);  // 5 samples, 15 features, no regularization
  EXPECT_THROW(f.solve(0.0, group_penalty(f.layout)), Error);
}

}  // namespace
}  // namespace forestpilot
