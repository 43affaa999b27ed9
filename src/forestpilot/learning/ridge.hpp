// Grouped ridge regression on normalized features, from sufficient statistics.
//
// With z the normalized features (normalization.hpp) of the training samples, the solution is
//
//     (w, b) = argmin  sum (y - w^T z - b)^2 + sum_i R_ii w_i^2,   R_ii = lambda * |g(i)|,
//
// |g(i)| the number of features in feature i's group (FeatureLayout::group_total), so that every
// group contributes alike whatever its size. The intercept b is not regularized; eliminating it
// gives (S_zz + R) w = S_zy with the centered scatters S of the training set, b = mean(y) - w^T
// mean(z). Constant features (scale 0) get w_i = 0.
//
// Cost: building the system reads the d x d statistics once (O(d^2)); each solve is one Cholesky
// factorization, d^3 / 3 multiply-adds (OpenBLAS potrf: about 1 s at d = 6099 on two cores).
// Memory: one d x d matrix of doubles, reused by every solve.
#pragma once

#include <Eigen/Core>
#include <span>

#include "forestpilot/learning/normalization.hpp"
#include "forestpilot/learning/statistics.hpp"

namespace forestpilot {

class FeatureLayout;

// A solution in normalized coordinates: u = weights^T z + bias.
struct RidgeSolution {
  Eigen::VectorXd weights;
  double bias = 0.0;
  double lambda = 0.0;
};

// The penalty factor |g(i)| of every feature of `layout`.
Eigen::VectorXd group_penalty(const FeatureLayout& layout);

class RidgeSystem {
 public:
  // The system of the union of `train` (all with the same reference point, e.g. one statistics
  // object or a pair), normalized by `normalization`, with penalty factors `penalty` (size d).
  // Throws forestpilot::Error when `train` holds no sample.
  RidgeSystem(std::span<const SufficientStatistics* const> train,
              const Normalization& normalization, const Eigen::VectorXd& penalty);

  // Solves for one lambda >= 0. Throws forestpilot::Error when the system is singular (lambda = 0
  // with fewer samples than features, or collinear features).
  RidgeSolution solve(double lambda);

  std::int64_t count() const { return count_; }

 private:
  int d_ = 0;
  std::int64_t count_ = 0;
  Eigen::MatrixXd work_;  // strict lower: S_zz; upper: Cholesky factor of the last solve
  Eigen::VectorXd base_diag_, penalty_, rhs_, zbar_;
  std::vector<bool> active_;
  double ybar_ = 0.0;
};

// Mean squared error of the normalized predictor `solution` on the samples of `data`, computed
// from their statistics alone: (1/n) sum (y - w^T z - b)^2. NaN when `data` is empty.
double mean_squared_error(const SufficientStatistics& data, const Normalization& normalization,
                          const RidgeSolution& solution);

}  // namespace forestpilot
