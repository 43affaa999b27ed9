#include "forestpilot/learning/ridge.hpp"

#include <cassert>
#include <cmath>
#include <limits>

#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/blas.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

using learning::blas::Triangle;

Eigen::VectorXd group_penalty(const FeatureLayout& layout) {
  const std::vector<int> group = layout.group_of_features();
  Eigen::VectorXd out(layout.dim());
  for (int i = 0; i < layout.dim(); ++i) out[i] = layout.group_total(group[i]);
  return out;
}

RidgeSystem::RidgeSystem(std::span<const SufficientStatistics* const> train,
                         const Normalization& normalization, const Eigen::VectorXd& penalty) {
  assert(!train.empty());
  d_ = train.front()->dim();
  assert(normalization.dim() == d_ && penalty.size() == d_);
  for (const auto* p : train) {
    assert(p->dim() == d_ && p->pending() == 0);
    assert(p->count() == 0 || p->reference() == train.front()->reference());
    count_ += p->count();
  }
  if (count_ == 0) throw Error("ridge regression: no training sample");
  const double n = static_cast<double>(count_);
  penalty_ = penalty;
  const Eigen::VectorXd inv = normalization.inverse_scale();
  active_.resize(d_);
  for (int i = 0; i < d_; ++i) active_[i] = inv[i] > 0;

  // first-order sums of the union (shifted by the shared reference c)
  Eigen::VectorXd s = Eigen::VectorXd::Zero(d_), t = Eigen::VectorXd::Zero(d_);
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(d_);
  double sy = 0.0;
  for (const auto* p : train) {
    s += p->sum_x();
    t += p->sum_xy();
    diag += p->gram_diagonal();
    sy += p->sum_y();
  }
  ybar_ = sy / n;
  // centered scatters in normalized coordinates: S_zz = D (M - s s^T / n) D, S_zy = D (t - s ybar)
  rhs_ = inv.cwiseProduct(t - s * ybar_);
  base_diag_ = inv.cwiseProduct(inv).cwiseProduct(diag - s.cwiseProduct(s) / n);
  const Eigen::VectorXd mu = normalization.mean - train.front()->reference();  // shifted mean
  zbar_ = inv.cwiseProduct(s / n - mu);

  // strict lower triangle of work_ <- S_zz, column by column (column i, rows j > i)
  work_.resize(d_, d_);
  for (int i = 0; i < d_; ++i) {
    double* col = &work_(0, i);
    for (int j = i + 1; j < d_; ++j) col[j] = 0.0;
    for (const auto* p : train) {
      const Eigen::Map<const Eigen::MatrixXd> g = p->gram_storage();
      if (p->uses_upper_triangle())
        for (int j = i + 1; j < d_; ++j) col[j] += g(i, j);
      else
        for (int j = i + 1; j < d_; ++j) col[j] += g(j, i);
    }
    for (int j = i + 1; j < d_; ++j) col[j] = inv[i] * inv[j] * (col[j] - s[i] * s[j] / n);
  }
}

RidgeSolution RidgeSystem::solve(double lambda) {
  assert(lambda >= 0);
  // upper triangle <- transpose of the stored lower triangle, in blocks for the cache
  constexpr int kBlock = 64;
  for (int jb = 0; jb < d_; jb += kBlock)
    for (int ib = 0; ib <= jb; ib += kBlock)
      for (int j = jb; j < std::min(d_, jb + kBlock); ++j)
        for (int i = ib; i < std::min(j, ib + kBlock); ++i) work_(i, j) = work_(j, i);
  for (int i = 0; i < d_; ++i)
    work_(i, i) = active_[i] ? base_diag_[i] + lambda * penalty_[i] : 1.0;

  RidgeSolution out;
  out.lambda = lambda;
  out.weights = rhs_;
  const Eigen::VectorXd diag = work_.diagonal();
  bool ok = learning::blas::potrf(Triangle::kUpper, d_, work_.data(), d_);
  // a pivot that lost (nearly) all of its diagonal means a (numerically) singular system
  for (int i = 0; ok && i < d_; ++i) ok = work_(i, i) * work_(i, i) > 1e-12 * diag[i];
  if (!ok)
    throw Error("ridge regression: the system is singular at lambda = " + std::to_string(lambda) +
                " (" + std::to_string(count_) + " samples, " + std::to_string(d_) +
                " features); use a larger lambda or more data");
  learning::blas::potrs(Triangle::kUpper, d_, 1, work_.data(), d_, out.weights.data(), d_);
  for (int i = 0; i < d_; ++i)
    if (!active_[i]) out.weights[i] = 0.0;
  out.bias = ybar_ - out.weights.dot(zbar_);
  return out;
}

double mean_squared_error(const SufficientStatistics& data, const Normalization& normalization,
                          const RidgeSolution& solution) {
  assert(data.pending() == 0);
  if (data.count() == 0) return std::numeric_limits<double>::quiet_NaN();
  const int d = data.dim();
  const double n = static_cast<double>(data.count());
  // in the statistics' shifted coordinates x~ = x - c: u = w_raw^T x~ + b~
  const Eigen::VectorXd w_raw = solution.weights.cwiseProduct(normalization.inverse_scale());
  const double b_shift = solution.bias - w_raw.dot(normalization.mean - data.reference());
  // w^T M w with M's strict triangle from storage (its diagonal is 0) plus the diagonal part
  Eigen::VectorXd mw(d);
  learning::blas::symv(data.uses_upper_triangle() ? Triangle::kUpper : Triangle::kLower, d, 1.0,
                       data.gram_storage().data(), d, w_raw.data(), 0.0, mw.data());
  const double wmw = w_raw.dot(mw) + w_raw.cwiseProduct(w_raw).dot(data.gram_diagonal());
  const double sse = data.sum_yy() - 2.0 * w_raw.dot(data.sum_xy()) - 2.0 * b_shift * data.sum_y() +
                     wmw + 2.0 * b_shift * w_raw.dot(data.sum_x()) + n * b_shift * b_shift;
  return std::max(0.0, sse) / n;
}

}  // namespace forestpilot
