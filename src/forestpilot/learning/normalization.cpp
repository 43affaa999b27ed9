#include "forestpilot/learning/normalization.hpp"

#include <cassert>
#include <cmath>

namespace forestpilot {

Normalization Normalization::from_statistics(std::span<const SufficientStatistics* const> parts) {
  assert(!parts.empty());
  const int d = parts.front()->dim();
  double n = 0.0;
  Eigen::VectorXd total = Eigen::VectorXd::Zero(d);
  for (const auto* p : parts) {
    assert(p->dim() == d);
    n += static_cast<double>(p->count());
    total += static_cast<double>(p->count()) * p->reference() + p->sum_x();
  }
  Normalization out;
  out.mean = n > 0 ? Eigen::VectorXd(total / n) : Eigen::VectorXd::Zero(d);
  // sum (x - mu)^2 = sum (x - c)^2 + 2 (c - mu) sum (x - c) + n (c - mu)^2, part by part
  Eigen::VectorXd squares = Eigen::VectorXd::Zero(d);
  for (const auto* p : parts) {
    if (p->count() == 0) continue;
    const Eigen::VectorXd off = p->reference() - out.mean;
    squares += p->gram_diagonal() + 2.0 * off.cwiseProduct(p->sum_x()) +
               static_cast<double>(p->count()) * off.cwiseProduct(off);
  }
  out.scale = Eigen::VectorXd::Zero(d);
  if (n > 0)
    for (int i = 0; i < d; ++i) {
      const double s = std::sqrt(std::max(0.0, squares[i] / n));
      out.scale[i] = s > 1e-10 * std::max(1.0, std::abs(out.mean[i])) ? s : 0.0;
    }
  return out;
}

Eigen::VectorXd Normalization::inverse_scale() const {
  Eigen::VectorXd inv(scale.size());
  for (Eigen::Index i = 0; i < scale.size(); ++i) inv[i] = scale[i] > 0 ? 1.0 / scale[i] : 0.0;
  return inv;
}

int Normalization::active_count() const {
  int count = 0;
  for (Eigen::Index i = 0; i < scale.size(); ++i) count += scale[i] > 0 ? 1 : 0;
  return count;
}

}  // namespace forestpilot
