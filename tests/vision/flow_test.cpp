// Tests src/forestpilot/vision/flow.cpp.
#include "forestpilot/vision/flow.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <vector>

#include "test_images.hpp"

namespace forestpilot {
namespace {

cv::Mat luma(const cv::Mat& bgr) {
  cv::Mat ycrcb, y;
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  cv::extractChannel(ycrcb, y, 0);
  return y;
}

TEST(Flow, ShiftOfTwoPixelsGivesMeanMagnitudeNearTwo) {
  const auto g = make_window_grid(320, 240, 15, 7);
  FlowFeatures flow(FlowMethod::dis_ultrafast);
  flow.prepare(g);
  std::vector<float> out(g.count() * kFlowValues, -1.0f);
  const cv::Mat a = testing::forest_like_frame(320, 240, 4);
  flow.compute(luma(a), {out.data(), kFlowValues, 0});
  for (float v : out) ASSERT_EQ(v, 0.0f);  // first frame
  flow.compute(luma(testing::shifted(a, 2, 0)), {out.data(), kFlowValues, 0});
  // inside the image (away from the replicated border) the field is a uniform shift to the right
  for (int wy = 1; wy < 6; ++wy)
    for (int wx = 1; wx < 14; ++wx) {
      const float* v = &out[(wy * 15 + wx) * kFlowValues];
      EXPECT_NEAR(v[2], 2.0, 0.3) << "mean |f| in window " << wx << "," << wy;
      EXPECT_LE(v[0], v[2]);
      EXPECT_GE(v[1], v[2]);
      EXPECT_LT(v[3], 0.5);  // little spread in fx
      EXPECT_LT(v[4], 0.5);
    }
  // the field points right
  EXPECT_NEAR(flow.field().at<cv::Vec2f>(120, 160)[0], 2.0, 0.3);
}

TEST(Flow, ResetForgetsThePreviousFrame) {
  const auto g = make_window_grid(320, 240, 15, 7);
  FlowFeatures flow(FlowMethod::dis_ultrafast);
  flow.prepare(g);
  std::vector<float> out(g.count() * kFlowValues);
  const cv::Mat a = testing::forest_like_frame(320, 240, 4);
  flow.compute(luma(a), {out.data(), kFlowValues, 0});
  flow.reset();
  flow.compute(luma(testing::shifted(a, 3, 0)), {out.data(), kFlowValues, 0});
  for (float v : out) ASSERT_EQ(v, 0.0f);
}

}  // namespace
}  // namespace forestpilot
