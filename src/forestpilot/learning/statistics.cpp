#include "forestpilot/learning/statistics.hpp"

#include <sys/mman.h>

#include <cassert>
#include <cmath>
#include <new>
#include <utility>

#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/blas.hpp"

namespace forestpilot {
namespace {

using learning::blas::Triangle;

// `n` values of T, all 0, in an anonymous mapping of their own: a page becomes resident when it is
// first written (reading an unwritten one gives zeros and costs no memory), and it goes back to
// the system when the buffer is destroyed. Transparent huge pages are refused, so that a written
// triangle does not bring in the other half of its matrix 2 MB at a time.
template <class T>
class ZeroPages {
 public:
  ZeroPages() = default;
  explicit ZeroPages(std::size_t n) : bytes_(n * sizeof(T)) {
    if (bytes_ == 0) return;
    void* p = mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
#ifdef MADV_NOHUGEPAGE
    madvise(p, bytes_, MADV_NOHUGEPAGE);  // advice only: its failure changes nothing but memory
#endif
    data_ = static_cast<T*>(p);
  }
  ZeroPages(ZeroPages&& o) noexcept
      : data_(std::exchange(o.data_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
  ZeroPages& operator=(ZeroPages&& o) noexcept {
    if (this != &o) {
      release();
      data_ = std::exchange(o.data_, nullptr);
      bytes_ = std::exchange(o.bytes_, 0);
    }
    return *this;
  }
  ZeroPages(const ZeroPages&) = delete;
  ZeroPages& operator=(const ZeroPages&) = delete;
  ~ZeroPages() {
    release();
  }

  T* data() const {
    return data_;
  }
  bool empty() const {
    return data_ == nullptr;
  }
  void release() {
    if (data_) munmap(data_, bytes_);
    data_ = nullptr;
    bytes_ = 0;
  }

 private:
  T* data_ = nullptr;
  std::size_t bytes_ = 0;
};

}  // namespace

// What two statistics of a pair share: M's storage, the reference point and batch scratch.
struct SufficientStatistics::Shared {
  ZeroPages<double> gram;  // d x d: strict triangles hold M of the owners; diagonal kept at 0
  Eigen::VectorXd reference;
  bool has_reference = false;
  ZeroPages<float> scratch_f;     // d x d float product of one batch (kFloat32), owners' triangles
  std::vector<double> scratch_d;  // d x batch shifted samples in double (kFloat64)
};

Validity StatisticsOptions::is_valid() const {
  if (batch_size < 1)
    return Invalid{"batch_size", "must be at least 1 (got " + std::to_string(batch_size) + ")"};
  return {};
}

SufficientStatistics::SufficientStatistics(int dim, const StatisticsOptions& options)
    : SufficientStatistics(dim, options, nullptr, true) {}

SufficientStatistics::SufficientStatistics(int dim, const StatisticsOptions& options,
                                           std::shared_ptr<Shared> shared, bool upper)
    : dim_(dim), options_(options), shared_(std::move(shared)), upper_(upper) {
  if (const Validity v = options_.is_valid(); !v) throw Error("statistics options: " + v.message());
  if (dim_ < 1) throw Error("statistics: the feature dimension must be at least 1");
  if (!shared_) {
    shared_ = std::make_shared<Shared>();
    shared_->gram = ZeroPages<double>(static_cast<std::size_t>(dim_) * dim_);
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
Eigen::Map<const Eigen::MatrixXd> SufficientStatistics::gram_storage() const {
  return {shared_->gram.data(), dim_, dim_};
}

double SufficientStatistics::gram(int i, int j) const {
  if (i == j) return diag_[i];
  if (i > j) std::swap(i, j);
  const std::size_t d = static_cast<std::size_t>(dim_);
  return upper_ ? shared_->gram.data()[j * d + i] : shared_->gram.data()[i * d + j];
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
    // syrk writes this object's triangle of the product only: that half alone becomes resident
    if (sh.scratch_f.empty()) sh.scratch_f = ZeroPages<float>(d * d);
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
  shared_->scratch_f.release();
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
  // M_ij += O_ij + delta_i so_j + so_i delta_j + no delta_i delta_j, symmetric in i and j; with
  // t = so + no delta it is O_ij + delta_i t_j + so_i delta_j, formed column by column over this
  // object's triangle of the storage (rows above the diagonal, or below it)
  const Eigen::VectorXd t = so + no * delta;
  const std::size_t d = static_cast<std::size_t>(dim_);
  double* g = sh.gram.data();
  const double* o = other.shared_->gram.data();
  const double* dl = delta.data();
  const double* s = so.data();
  for (std::size_t c = 0; c < d; ++c) {
    const std::size_t lo = upper_ ? 0 : c + 1;
    const std::size_t hi = upper_ ? c : d;
    const double tc = t[static_cast<Eigen::Index>(c)], dc = dl[c];
    double* gc = g + c * d;
    if (other.upper_ == upper_) {
      const double* oc = o + c * d;
      for (std::size_t r = lo; r < hi; ++r) gc[r] += oc[r] + dl[r] * tc + s[r] * dc;
    } else {  // the other triangle: O's entry (r, c) is stored at (c, r)
      for (std::size_t r = lo; r < hi; ++r) gc[r] += o[r * d + c] + dl[r] * tc + s[r] * dc;
    }
    diag_[c] += other.diag_[c] + 2.0 * dc * s[c] + no * dc * dc;
  }
  sum_xy_ += other.sum_xy_ + delta * other.sum_y_;
  sum_x_ += so + no * delta;
  sum_y_ += other.sum_y_;
  sum_yy_ += other.sum_yy_;
  count_ += other.count_;
}

std::size_t SufficientStatistics::pair_state_size(int dim) {
  const std::size_t d = static_cast<std::size_t>(dim);
  return 1 + d + 2 * (3 + 3 * d);
}

std::span<double> SufficientStatistics::shared_matrix() {
  return {shared_->gram.data(), static_cast<std::size_t>(dim_) * dim_};
}

std::vector<double> SufficientStatistics::pair_state(SufficientStatistics& first,
                                                     SufficientStatistics& second) {
  assert(first.shared_ == second.shared_);
  first.flush();
  second.flush();
  std::vector<double> out;
  out.reserve(pair_state_size(first.dim_));
  out.push_back(first.shared_->has_reference ? 1.0 : 0.0);
  const Eigen::VectorXd& c = first.shared_->reference;
  out.insert(out.end(), c.data(), c.data() + c.size());
  for (const SufficientStatistics* s : {&first, &second}) {
    out.push_back(static_cast<double>(s->count_));
    out.push_back(s->sum_y_);
    out.push_back(s->sum_yy_);
    for (const Eigen::VectorXd* v : {&s->sum_x_, &s->sum_xy_, &s->diag_})
      out.insert(out.end(), v->data(), v->data() + v->size());
  }
  return out;
}

void SufficientStatistics::restore_pair_state(SufficientStatistics& first,
                                              SufficientStatistics& second,
                                              std::span<const double> state) {
  const int d = first.dim_;
  if (state.size() != pair_state_size(d) || second.dim_ != d || first.shared_ != second.shared_)
    throw Error("statistics: a received state of " + std::to_string(state.size()) +
                " numbers does not fit " + std::to_string(d) + "-feature statistics");
  std::size_t at = 0;
  first.shared_->has_reference = state[at++] != 0.0;
  auto take = [&](Eigen::VectorXd& v) {
    for (int i = 0; i < d; ++i) v[i] = state[at++];
  };
  take(first.shared_->reference);
  for (SufficientStatistics* s : {&first, &second}) {
    s->count_ = static_cast<std::int64_t>(state[at++]);
    s->sum_y_ = state[at++];
    s->sum_yy_ = state[at++];
    take(s->sum_x_);
    take(s->sum_xy_);
    take(s->diag_);
    s->pending_ = 0;
  }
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
