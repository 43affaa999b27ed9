// Synthetic regression data shared by the learning tests (tests/learning/).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "forestpilot/core/rng.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot::testing {

// A small layout with groups of different sizes: "a" 5 per window and "b" 1 per window over 2 x 1
// windows, then flight group "c" of 3: 15 features, |a| = 10, |b| = 2, |c| = 3.
inline FeatureLayout small_layout() {
  return FeatureLayout(2, 1, {{"a", 5, true}, {"b", 1, true}, {"c", 3, false}});
}

// n samples (rows of x, float) with means far from 0 and scales far from 1, and labels
// y = x^T beta + noise.
struct Samples {
  Eigen::MatrixXf x;  // n x d
  Eigen::VectorXd y;
};

inline Samples make_samples(int n, int d, std::uint64_t seed, double noise = 0.1) {
  Rng rng(seed, "learning-test");
  Samples s{Eigen::MatrixXf(n, d), Eigen::VectorXd(n)};
  Eigen::VectorXd beta(d), mean(d), scale(d);
  for (int j = 0; j < d; ++j) {
    beta[j] = rng.normal();
    mean[j] = rng.uniform(-50.0, 50.0);
    scale[j] = std::exp(rng.uniform(-3.0, 3.0));
  }
  for (int i = 0; i < n; ++i) {
    double y = rng.normal(0.0, noise);
    for (int j = 0; j < d; ++j) {
      const double z = rng.normal();
      s.x(i, j) = static_cast<float>(mean[j] + scale[j] * z);
      y += beta[j] * z / d;
    }
    s.y[i] = y;
  }
  return s;
}

}  // namespace forestpilot::testing
