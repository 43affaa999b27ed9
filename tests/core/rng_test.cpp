// Tests src/forestpilot/core/rng.cpp.
#include "forestpilot/core/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace forestpilot {
namespace {

TEST(Rng, SameSeedSameStream) {
  Rng a(42, "purpose", 3);
  Rng b(42, "purpose", 3);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next(), b.next());
}

TEST(Rng, PurposeAndIndexSeparateStreams) {
  EXPECT_NE(derive_seed(1, "a"), derive_seed(1, "b"));
  EXPECT_NE(derive_seed(1, "a", 0), derive_seed(1, "a", 1));
  EXPECT_NE(derive_seed(1, "a", 0, 1), derive_seed(1, "a", 1, 0));
  EXPECT_NE(derive_seed(1, "a"), derive_seed(2, "a"));
}

TEST(Rng, UniformAndNormalMoments) {
  Rng rng(7);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = rng.normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.02);
}

TEST(Rng, PoissonMean) {
  Rng rng(11);
  for (double mean : {0.3, 4.0, 60.0}) {
    double s = 0;
    const int n = 50000;
    for (int i = 0; i < n; ++i) s += rng.poisson(mean);
    EXPECT_NEAR(s / n, mean, 0.03 * mean + 0.01) << "mean " << mean;
  }
  EXPECT_EQ(rng.poisson(0.0), 0);
}

TEST(Rng, BelowIsInRangeAndCoversIt) {
  Rng rng(5);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 7000; ++i) ++counts[rng.below(7)];
  for (int c : counts) EXPECT_GT(c, 800);
}

}  // namespace
}  // namespace forestpilot
