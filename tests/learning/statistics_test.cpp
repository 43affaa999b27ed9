// Tests src/forestpilot/learning/statistics.cpp.
#include "forestpilot/learning/statistics.hpp"

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <vector>

#include "test_data.hpp"

namespace forestpilot {
namespace {

// centered scatter S_ij = sum (x_i - mean_i)(x_j - mean_j), independent of the reference point
Eigen::MatrixXd scatter(const SufficientStatistics& s) {
  const int d = s.dim();
  const double n = static_cast<double>(s.count());
  Eigen::MatrixXd out(d, d);
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) out(i, j) = s.gram(i, j) - s.sum_x()[i] * s.sum_x()[j] / n;
  return out;
}

Eigen::MatrixXd direct_scatter(const Eigen::MatrixXf& x) {
  const Eigen::MatrixXd xd = x.cast<double>();
  const Eigen::RowVectorXd mean = xd.colwise().mean();
  const Eigen::MatrixXd c = xd.rowwise() - mean;
  return c.transpose() * c;
}

void add_rows(SufficientStatistics& s, const testing::Samples& data, int begin, int end) {
  for (int i = begin; i < end; ++i) {
    const Eigen::VectorXf row = data.x.row(i).transpose();
    s.add({row.data(), static_cast<std::size_t>(row.size())}, data.y[i]);
  }
}

TEST(SufficientStatistics, MatchDirectSumsInBothPrecisions) {
  const auto data = testing::make_samples(500, 12, 1);
  const Eigen::MatrixXd expected = direct_scatter(data.x);
  for (auto precision : {BatchPrecision::kFloat32, BatchPrecision::kFloat64}) {
    SufficientStatistics s(12, {.batch_size = 64, .precision = precision});
    add_rows(s, data, 0, 500);
    s.flush();
    ASSERT_EQ(s.count(), 500);
    const double tol = precision == BatchPrecision::kFloat32 ? 1e-5 : 1e-10;
    EXPECT_LT((scatter(s) - expected).norm(), tol * expected.norm());
    EXPECT_LT((s.mean() - data.x.cast<double>().colwise().mean().transpose()).norm(), tol * 50);
    EXPECT_NEAR(s.sum_y(), data.y.sum(), 1e-9);
    EXPECT_NEAR(s.sum_yy(), data.y.squaredNorm(), 1e-9);
  }
}

TEST(SufficientStatistics, TwoHalvesAddUpToTheWhole) {
  const auto data = testing::make_samples(300, 9, 2);
  SufficientStatistics whole(9, {.batch_size = 50});
  SufficientStatistics first(9, {.batch_size = 32});
  SufficientStatistics second(9, {.batch_size = 17});
  add_rows(whole, data, 0, 300);
  add_rows(first, data, 0, 120);
  add_rows(second, data, 120, 300);
  whole.flush();
  first.merge(second);  // different reference points (each its first batch's mean)
  ASSERT_NE(second.reference(), first.reference());
  EXPECT_EQ(first.count(), whole.count());
  EXPECT_NEAR(first.sum_y(), whole.sum_y(), 1e-9);
  EXPECT_NEAR(first.sum_yy(), whole.sum_yy(), 1e-9);
  EXPECT_LT((first.mean() - whole.mean()).norm(), 1e-6 * whole.mean().norm());
  const Eigen::MatrixXd sw = scatter(whole);
  EXPECT_LT((scatter(first) - sw).norm(), 1e-6 * sw.norm());
  // the cross term: sum (x - mean) y
  const auto centered_xy = [](const SufficientStatistics& s) {
    return Eigen::VectorXd(s.sum_xy() - s.sum_x() * s.sum_y() / static_cast<double>(s.count()));
  };
  EXPECT_LT((centered_xy(first) - centered_xy(whole)).norm(), 1e-6 * centered_xy(whole).norm());
}

TEST(SufficientStatistics, PairSharesOneMatrixWithoutMixingTheTwoSets) {
  const auto data = testing::make_samples(200, 7, 3);
  auto [upper, lower] = SufficientStatistics::make_pair(7, {.batch_size = 16});
  SufficientStatistics alone_a(7), alone_b(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::VectorXf row = data.x.row(i).transpose();
    const std::span<const float> x(row.data(), 7);
    (i % 3 == 0 ? lower : upper).add(x, data.y[i]);
    (i % 3 == 0 ? alone_b : alone_a).add(x, data.y[i]);
  }
  upper.flush();
  lower.flush();
  alone_a.flush();
  alone_b.flush();
  EXPECT_EQ(upper.gram_storage().data(), lower.gram_storage().data());
  EXPECT_EQ(upper.reference(), lower.reference());
  EXPECT_EQ(lower.count(), alone_b.count());
  EXPECT_LT((scatter(upper) - scatter(alone_a)).norm(), 1e-6 * scatter(alone_a).norm());
  EXPECT_LT((scatter(lower) - scatter(alone_b)).norm(), 1e-6 * scatter(alone_b).norm());
  // the shared matrix's diagonal stays 0: each set keeps its own
  for (int i = 0; i < 7; ++i) EXPECT_EQ(upper.gram_storage()(i, i), 0.0);
}

// Pages of `bytes` at `p` that are resident (mincore).
std::size_t resident_pages(const void* p, std::size_t bytes) {
  const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  std::vector<unsigned char> in((bytes + page - 1) / page);
  EXPECT_EQ(mincore(const_cast<void*>(p), bytes, in.data()), 0);
  std::size_t n = 0;
  for (const unsigned char c : in) n += c & 1;
  return n;
}

TEST(SufficientStatistics, ASetWithoutSamplesTakesNoMemoryOfThePairsMatrix) {
  constexpr int kD = 2048;  // a column of the matrix spans several pages
  const auto data = testing::make_samples(64, kD, 4);
  auto [first, second] = SufficientStatistics::make_pair(kD, {.batch_size = 32});
  add_rows(first, data, 0, 40);
  first.release_buffers();
  // resident: the pages of the first set's strict upper triangle, no other
  const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  const std::size_t column = kD * sizeof(double);
  std::size_t upper_pages = 0;
  for (std::size_t c = 1; c < kD; ++c) upper_pages += (c * sizeof(double) + page - 1) / page;
  ASSERT_EQ(column % page, 0u);
  const std::size_t bytes = column * kD;
  const double* m = first.gram_storage().data();
  EXPECT_LE(resident_pages(m, bytes), upper_pages);
  EXPECT_LT(upper_pages, 2 * (bytes / page) / 3);
  // the second set's samples bring in the rest
  add_rows(second, data, 40, 64);
  second.release_buffers();
  EXPECT_EQ(resident_pages(m, bytes), bytes / page);
  EXPECT_EQ(first.count(), 40);
  EXPECT_EQ(second.count(), 24);
}

TEST(SufficientStatistics, RejectsBadOptions) {
  EXPECT_EQ(StatisticsOptions{.batch_size = 0}.is_valid().message(),
            "batch_size must be at least 1 (got 0)");
}

}  // namespace
}  // namespace forestpilot
