#include "forestpilot/learning/statistics.hpp"

#include <cassert>
#include <cmath>

#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/blas.hpp"

namespace forestpilot {

using learning::blas::Triangle;

// What two statistics of a pair share: M's storage, the reference point and batch scratch.
struct SufficientStatistics::Shared {
  Eigen::MatrixXd gram;  // strict triangles hold M of the owners; diagonal kept at 0
  Eigen::VectorXd reference;
  bool has_reference = false;
  std::vector<float> scratch_f;   // d x d float product of one batch (kFloat32)
  std::vector<double> scratch_d;  // d x batch shifted samples in double (kFloat64)
};

bool StatisticsOptions::is_valid(std::string* error) const {
  if (batch_size < 1) {
    if (error) *error = "batch_size must be at least 1 (got " + std::to_string(batch_size) + ")";
    return false;
  }
  return true;
}

SufficientStatistics::SufficientStatistics(int dim, const StatisticsOptions& options)
    : SufficientStatistics(dim, options, nullptr, true) {}

SufficientStatistics::SufficientStatistics(int dim, const StatisticsOptions& options,
                                           std::shared_ptr<Shared> shared, bool upper)
    : dim_(dim), options_(options), shared_(std::move(shared)), upper_(upper) {
  std::string why;
  if (!options_.is_valid(&why)) throw Error("statistics options: " + why);
  if (dim_ < 1) throw Error("statistics: the feature dimension must be at least 1");
  if (!shared_) {
    shared_ = std::make_shared<Shared>();
    shared_->gram = Eigen::MatrixXd::Zero(dim_, dim_);
    shared_->reference = Eigen::VectorXd::Zero(dim_);
  }
  sum_x_ = Eigen::VectorXd::Zero(dim_);
  sum_xy_ = Eigen::VectorXd::Zero(dim_);
  diag_ = Eigen::VectorXd::Zero(dim_);
}

std::pair<SufficientStatistics, SufficientStatistics> SufficientStatistics::make_pair(
    int dim, const StatisticsOptions& options) {
  SufficientStatistics first(dim, options);
  SufficientStatistics second(dim, options, first.shared_, false);
  return {std::move(first), std::move(second)};
}

SufficientStatistics::SufficientStatistics(SufficientStatistics&&) noexcept = default;
SufficientStatistics& SufficientStatistics::operator=(SufficientStatistics&&) noexcept = default;
SufficientStatistics::~SufficientStatistics() = default;

const Eigen::VectorXd& SufficientStatistics::reference() const {
  return shared_->reference;
}
const Eigen::MatrixXd& SufficientStatistics::gram_storage() const {
  return shared_->gram;
}

double* SufficientStatistics::gram_entry(int i, int j) {
  assert(i < j);
  return upper_ ? &shared_->gram(i, j) : &shared_->gram(j, i);
}

double SufficientStatistics::gram(int i, int j) const {
  if (i == j) return diag_[i];
  if (i > j) std::swap(i, j);
  return upper_ ? shared_->gram(i, j) : shared_->gram(j, i);
}

void SufficientStatistics::add(std::span<const float> x, double y) {
  assert(static_cast<int>(x.size()) == dim_);
  if (batch_.empty()) {
    batch_.resize(static_cast<std::size_t>(dim_) * options_.batch_size);
    batch_y_.resize(options_.batch_size);
  }
  std::copy(x.begin(), x.end(), batch_.begin() + static_cast<std::ptrdiff_t>(pending_) * dim_);
  batch_y_[pending_] = y;
  if (++pending_ == options_.batch_size) flush();
}

void SufficientStatistics::flush() {
  if (pending_ == 0) return;
  const int k = pending_;
  const std::size_t d = static_cast<std::size_t>(dim_);
  Shared& sh = *shared_;

  // the first batch's mean becomes the reference point of every later sample
  if (!sh.has_reference) {
    sh.reference.setZero();
    for (int s = 0; s < k; ++s)
      for (std::size_t i = 0; i < d; ++i) sh.reference[i] += batch_[s * d + i];
    sh.reference /= k;
    sh.has_reference = true;
  }

  // shift by the reference (in double), accumulate the first-order sums
  const bool f32 = options_.precision == BatchPrecision::kFloat32;
  if (!f32) sh.scratch_d.resize(d * options_.batch_size);
  for (int s = 0; s < k; ++s) {
    const double y = batch_y_[s];
    for (std::size_t i = 0; i < d; ++i) {
      const double v = static_cast<double>(batch_[s * d + i]) - sh.reference[i];
      if (f32) {
        const float vf = static_cast<float>(v);
        batch_[s * d + i] = vf;
        sum_x_[i] += vf;
        sum_xy_[i] += vf * y;
      } else {
        sh.scratch_d[s * d + i] = v;
        sum_x_[i] += v;
        sum_xy_[i] += v * y;
      }
    }
    sum_y_ += y;
    sum_yy_ += y * y;
  }

  // second-order sums: one symmetric rank-k update on this object's triangle
  const Triangle tri = upper_ ? Triangle::kUpper : Triangle::kLower;
  double* g = sh.gram.data();
  if (f32) {
    sh.scratch_f.resize(d * d);
    float* c = sh.scratch_f.data();
    learning::blas::syrk(tri, dim_, k, 1.0f, batch_.data(), dim_, 0.0f, c, dim_);
    for (std::size_t j = 0; j < d; ++j) {
      const std::size_t lo = upper_ ? 0 : j + 1;
      const std::size_t hi = upper_ ? j : d;
      for (std::size_t i = lo; i < hi; ++i) g[j * d + i] += c[j * d + i];
      diag_[j] += c[j * d + j];
    }
  } else {
    learning::blas::syrk(tri, dim_, k, 1.0, sh.scratch_d.data(), dim_, 1.0, g, dim_);
    for (std::size_t j = 0; j < d; ++j) {
      diag_[j] += g[j * d + j];
      g[j * d + j] = 0.0;  // the shared diagonal stays 0: each owner keeps its own
    }
  }
  count_ += k;
  pending_ = 0;
}

void SufficientStatistics::release_buffers() {
  flush();
  std::vector<float>().swap(batch_);
  std::vector<double>().swap(batch_y_);
  std::vector<float>().swap(shared_->scratch_f);
  std::vector<double>().swap(shared_->scratch_d);
}

void SufficientStatistics::merge(SufficientStatistics& other) {
  if (other.dim_ != dim_)
    throw Error("statistics: cannot merge " + std::to_string(other.dim_) +
                "-feature statistics into " + std::to_string(dim_) + "-feature ones");
  assert(&other != this);
  flush();
  other.flush();
  if (other.count_ == 0) return;
  Shared& sh = *shared_;
  if (!sh.has_reference) {
    sh.reference = other.reference();
    sh.has_reference = true;
  }
  // re-reference: (x - c) = (x - a) + delta with delta = a - c
  const Eigen::VectorXd delta = other.reference() - sh.reference;
  const double no = static_cast<double>(other.count_);
  const Eigen::VectorXd& so = other.sum_x_;
  for (int j = 0; j < dim_; ++j) {
    for (int i = 0; i < j; ++i)
      *gram_entry(i, j) +=
          other.gram(i, j) + delta[i] * so[j] + so[i] * delta[j] + no * delta[i] * delta[j];
    diag_[j] += other.diag_[j] + 2.0 * delta[j] * so[j] + no * delta[j] * delta[j];
  }
  sum_xy_ += other.sum_xy_ + delta * other.sum_y_;
  sum_x_ += so + no * delta;
  sum_y_ += other.sum_y_;
  sum_yy_ += other.sum_yy_;
  count_ += other.count_;
}

Eigen::VectorXd SufficientStatistics::mean() const {
  if (count_ == 0) return Eigen::VectorXd::Zero(dim_);
  return reference() + sum_x_ / static_cast<double>(count_);
}

Eigen::VectorXd SufficientStatistics::variance() const {
  if (count_ == 0) return Eigen::VectorXd::Zero(dim_);
  const double n = static_cast<double>(count_);
  const Eigen::VectorXd m = sum_x_ / n;
  return (diag_ / n - m.cwiseProduct(m)).cwiseMax(0.0);
}

}  // namespace forestpilot
