// Tests src/forestpilot/vision/laws.cpp.
#include "forestpilot/vision/laws.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <vector>

#include "test_images.hpp"

namespace forestpilot {
namespace {

std::vector<float> laws_of(const cv::Mat& bgr, const WindowGrid& g) {
  cv::Mat ycrcb, p[3];
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::split(ycrcb, p);
  LawsFeatures laws;
  laws.prepare(g);
  std::vector<float> out(g.count() * kLawsValues, -1.0f);
  laws.compute(p[0], p[1], p[2], {out.data(), kLawsValues, 0});
  return out;
}

TEST(Laws, ConstantImageHasItsLevelAndNoEdgeOrSpotEnergy) {
  const auto g = make_window_grid(320, 240, 15, 7);
  const cv::Mat img(240, 320, CV_8UC3, cv::Scalar(90, 120, 200));
  cv::Mat ycrcb;
  cv::cvtColor(img, ycrcb, cv::COLOR_BGR2YCrCb);
  const cv::Vec3b level = ycrcb.at<cv::Vec3b>(0, 0);
  const auto out = laws_of(img, g);
  for (int w = 0; w < g.count(); ++w) {
    const float* v = &out[w * kLawsValues];
    EXPECT_NEAR(v[0], level[0] / 255.0, 1e-6);  // LL on Y is the local mean
    EXPECT_NEAR(v[1], level[1] / 255.0, 1e-6);
    EXPECT_NEAR(v[2], level[2] / 255.0, 1e-6);
    for (int k = 3; k < kLawsValues; ++k) ASSERT_EQ(v[k], 0.0f) << "mask " << k;
  }
}

TEST(Laws, VerticalStripesExciteEdgesNotTheYChannelMixers) {
  // stripes with period 8 vary along x only: LE (horizontal edge mask) fires, EE and SS do not
  const auto g = make_window_grid(320, 240, 15, 7);
  const auto out = laws_of(testing::vertical_stripes(320, 240, 8), g);
  for (int w = 0; w < g.count(); ++w) {
    const float* v = &out[w * kLawsValues];
    EXPECT_GT(v[3], 0.05f);  // LE
    EXPECT_EQ(v[5], 0.0f);   // EE: needs variation along y too
    EXPECT_EQ(v[6], 0.0f);   // ES
    EXPECT_EQ(v[7], 0.0f);   // SS
    EXPECT_GT(v[4], 0.0f);   // LS sees the stripe edges as spots along x
  }
}

TEST(Laws, ReflectedBorderMatchesFilter2D) {
  // a single bright pixel at the corner: border handling is BORDER_REFLECT_101
  const auto g = make_window_grid(16, 16, 1, 1);
  cv::Mat img(16, 16, CV_8UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3b>(0, 0) = cv::Vec3b(255, 255, 255);
  const auto out = laws_of(img, g);
  cv::Mat ycrcb, y;
  cv::cvtColor(img, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::extractChannel(ycrcb, y, 0);
  y.convertTo(y, CV_64F, 1.0 / 255);
  const cv::Mat E = (cv::Mat_<double>(1, 3) << -1, 0, 1);
  cv::Mat r;
  cv::filter2D(y, r, CV_64F, E.t() * E, cv::Point(-1, -1), 0, cv::BORDER_REFLECT_101);
  EXPECT_NEAR(out[5], cv::mean(cv::abs(r))[0], 1e-7);
}

}  // namespace
}  // namespace forestpilot
