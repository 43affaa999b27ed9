// Tests src/forestpilot/vision/structure_tensor.cpp.
#include "forestpilot/vision/structure_tensor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "forestpilot/core/rng.hpp"
#include "test_images.hpp"

namespace forestpilot {
namespace {

std::vector<float> tensor_of(const cv::Mat& bgr, const WindowGrid& g) {
  cv::Mat ycrcb, y;
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::extractChannel(ycrcb, y, 0);
  StructureTensorFeatures st;
  st.prepare(g);
  std::vector<float> out(g.count() * kTensorBins, -1.0f);
  st.compute(y, {out.data(), kTensorBins, 0});
  return out;
}

TEST(StructureTensor, BinAgreesWithAtan2) {
  Rng rng(3);
  int disagreements = 0;
  for (int i = 0; i < 200000; ++i) {
    const float u = static_cast<float>(rng.normal()), v = static_cast<float>(rng.normal());
    double phi = std::atan2(double(v), double(u)) / 2;
    if (phi < 0) phi += M_PI;
    const int expect = std::min(14, int(std::floor(15 * phi / M_PI)));
    if (tensor_bin(u, v) != expect) ++disagreements;
  }
  // only draws within float rounding of a bin edge may disagree
  EXPECT_LE(disagreements, 3);
  EXPECT_EQ(tensor_bin(1.0f, 0.0f), 0);
  EXPECT_EQ(tensor_bin(0.0f, 0.0f), 0);
  EXPECT_EQ(tensor_bin(-1.0f, 0.0f), 7);    // phi = pi / 2
  EXPECT_EQ(tensor_bin(1.0f, -1e-9f), 14);  // phi just below pi
  EXPECT_EQ(tensor_bin(0.0f, 1.0f), 3);     // phi = pi / 4: bin floor(3.75)
}

TEST(StructureTensor, ConstantImageHasAnEmptyHistogram) {
  const auto g = make_window_grid(320, 240, 15, 7);
  const auto out = tensor_of(cv::Mat(240, 320, CV_8UC3, cv::Scalar(90, 120, 200)), g);
  for (float v : out) ASSERT_EQ(v, 0.0f);
}

TEST(StructureTensor, VerticalStripesPutTheMassInTheGradientDirectionBin) {
  // intensity varies along x: the gradient is horizontal, phi = 0, bin 0
  const auto g = make_window_grid(320, 240, 15, 7);
  const auto out = tensor_of(testing::vertical_stripes(320, 240, 8), g);
  for (int w = 0; w < g.count(); ++w) {
    double total = 0;
    for (int k = 0; k < kTensorBins; ++k) total += out[w * kTensorBins + k];
    ASSERT_GT(total, 0.0);
    EXPECT_GT(out[w * kTensorBins + 0], 0.999 * total) << "window " << w;
  }
}

TEST(StructureTensor, HorizontalStripesGoToTheMiddleBin) {
  const auto g = make_window_grid(240, 320, 5, 5);
  cv::Mat img;
  cv::rotate(testing::vertical_stripes(320, 240, 8), img, cv::ROTATE_90_CLOCKWISE);
  const auto out = tensor_of(img, g);
  // gradient along y: phi = pi / 2, bin 7
  for (int w = 0; w < g.count(); ++w) EXPECT_GT(out[w * kTensorBins + 7], 0.0f);
  EXPECT_EQ(out[0], 0.0f);
}

}  // namespace
}  // namespace forestpilot
