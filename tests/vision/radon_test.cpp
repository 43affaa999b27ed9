// Tests src/forestpilot/vision/radon.cpp.
#include "forestpilot/vision/radon.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "forestpilot/vision/layout.hpp"

namespace forestpilot {
namespace {

std::vector<float> radon_of(const cv::Mat& y, const WindowGrid& g) {
  RadonFeatures radon;
  radon.prepare(g);
  std::vector<float> out(g.count() * kRadonSize, 0.0f);
  radon.compute(y, {out.data(), kRadonSize, 0});
  return out;
}

TEST(Radon, BinsCoverMinusRToR) {
  EXPECT_EQ(radon_bin(-10.0, 10.0), 0);
  EXPECT_EQ(radon_bin(10.0, 10.0), 14);
  EXPECT_EQ(radon_bin(0.0, 10.0), 7);
  EXPECT_EQ(radon_bin(-10.0 + 20.0 / 15 + 1e-9, 10.0), 1);
}

TEST(Radon, ConstantImageGivesEqualMaximaPerAngleInEveryWindow) {
  const auto g = make_window_grid(320, 240, 15, 7);
  const int level = 128;
  const auto out = radon_of(cv::Mat(240, 320, CV_8UC1, cv::Scalar(level)), g);
  // expected: the largest number of window pixels in one bin, times the level, over the pixels
  const double R = std::sqrt(40.0 * 40 + 60.0 * 60) / 2;
  for (int k = 0; k < kRadonAngles; ++k) {
    const double th = k * 12.0 * M_PI / 180.0;
    std::vector<int> count(15, 0);
    for (int y = 0; y < 60; ++y)
      for (int x = 0; x < 40; ++x)
        ++count[radon_bin((x - 19.5) * std::cos(th) + (y - 29.5) * std::sin(th), R)];
    std::sort(count.begin(), count.end(), std::greater<>());
    const double expect_max = count[0] * (level / 255.0) / 2400.0;
    const double expect_second = count[1] * (level / 255.0) / 2400.0;
    for (int w = 0; w < g.count(); ++w) {
      ASSERT_NEAR(out[w * 30 + 2 * k], expect_max, 1e-7) << "angle " << k << " window " << w;
      ASSERT_NEAR(out[w * 30 + 2 * k + 1], expect_second, 1e-7);
    }
    // the window is mirror-symmetric, so theta and 180 - theta see the same bins
    if (k > 0) {
      EXPECT_NEAR(out[2 * k], out[2 * (15 - k)], 1e-7);
    }
  }
}

TEST(Radon, VerticalEdgeIsStrongestAtZeroDegrees) {
  // one window; left half dark, right half bright: at theta = 0 (vertical lines) a bin holds only
  // bright columns, at 84 degrees every bin mixes both halves
  const auto g = make_window_grid(40, 60, 1, 1);
  cv::Mat y(60, 40, CV_8UC1, cv::Scalar(0));
  y(cv::Rect(20, 0, 20, 60)).setTo(255);
  const auto out = radon_of(y, g);
  const double full_column_bin = out[0];
  EXPECT_GT(full_column_bin, out[2 * 7]);
  // theta = 0: bins are vertical stripes of width 2R/15 = 4.8 px; the brightest holds 5 columns
  EXPECT_NEAR(full_column_bin, 5 * 60 / 2400.0, 1e-7);
}

TEST(Radon, WindowsAreIndependentOfTheirNeighbours) {
  // a bright square inside window 0 only changes windows that contain it
  const auto g = make_window_grid(320, 240, 15, 7);
  cv::Mat y(240, 320, CV_8UC1, cv::Scalar(10));
  const auto before = radon_of(y, g);
  y(cv::Rect(2, 2, 10, 10)).setTo(250);
  const auto after = radon_of(y, g);
  EXPECT_NE(before[0], after[0]);
  for (int i = 30; i < g.count() * 30; ++i) ASSERT_EQ(before[i], after[i]) << i;
}

}  // namespace
}  // namespace forestpilot
