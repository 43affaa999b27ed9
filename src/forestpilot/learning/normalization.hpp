// Feature normalization: every feature shifted and scaled to mean 0, variance 1 over all the
// aggregated training data, z_i = (x_i - mean_i) / scale_i. A feature whose variance is zero (or
// lost in rounding, scale_i <= 1e-10 * max(1, |mean_i|)) gets scale 0 and is left at z_i = 0, so
// its weight is 0.
#pragma once

#include <Eigen/Core>
#include <span>

#include "forestpilot/learning/statistics.hpp"

namespace forestpilot {

struct Normalization {
  Eigen::VectorXd mean;   // per feature, in the feature's units
  Eigen::VectorXd scale;  // population standard deviation; 0 = constant feature (ignored)

  // Mean and variance over the union of the samples of `parts` (any reference points).
  static Normalization from_statistics(std::span<const SufficientStatistics* const> parts);

  int dim() const { return static_cast<int>(mean.size()); }
  // 1 / scale, and 0 for constant features.
  Eigen::VectorXd inverse_scale() const;
  // Number of features with a nonzero scale.
  int active_count() const;
};

}  // namespace forestpilot
