// Tests src/forestpilot/vision/feature_extractor.cpp.
#include "forestpilot/vision/feature_extractor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "forestpilot/core/error.hpp"
#include "reference_features.hpp"
#include "test_images.hpp"

namespace forestpilot {
namespace {

using testing::forest_like_frame;
using testing::reference_visual_features;
using testing::shifted;

std::vector<float> compute(FeatureExtractor& fx, const cv::Mat& frame) {
  std::vector<float> v(fx.layout().dim(), -1.0f);
  fx.compute(frame, v);
  return v;
}

// The largest relative error |fast - reference| / |reference| each group may show against the
// direct transcription on the frames of these tests, just above what it shows (no absolute
// allowance: a reference of 0 must come out 0), so that a regression of a float rounding or two
// fails. Measured over the four frame sizes below (GCC 12; Clang 14 within the same bounds):
// radon 5.9e-8 and Laws 5.9e-8, one rounding to float (2^-24 = 6.0e-8) of an exact integer sum
// scaled in double; flow 1.1e-7 (magnitudes in float); the structure tensor 4.0e-7 (the tensor in
// float, the Gaussian's sums in another order than OpenCV's). Absolute: at most 3.7e-9, 3.0e-8,
// 1.2e-7 and 1.6e-10. A pixel within float rounding of an orientation-bin edge may land in the
// neighbouring bin; on these frames none does (on other frames: up to 9e-3 relative, 1e-7
// absolute in one bin).
double relative_tolerance(const std::string& group) {
  if (group == kRadon || group == kLaws) return 6e-8;
  if (group == kFlow) return 1.5e-7;
  if (group == kStructureTensor) return 5e-7;
  ADD_FAILURE() << "no tolerance for group " << group;
  return 0.0;
}

// Every value agrees with the direct transcription of the spec within relative_tolerance(); prints
// the largest errors measured per group.
void expect_matches_reference(const FeatureOptions& options, int width, int height) {
  const cv::Mat prev = forest_like_frame(width, height, 3);
  const cv::Mat frame = shifted(prev, 1.5, 0.5);
  FeatureExtractor fx(options);
  compute(fx, prev);
  const auto fast = compute(fx, frame);
  const auto ref = reference_visual_features(frame, prev, options);
  const auto& layout = fx.layout();
  const auto groups = layout.group_of_features();
  std::vector<double> max_relative(layout.groups().size(), 0.0),
      max_absolute(layout.groups().size(), 0.0);
  int checked = 0;
  for (int i = 0; i < layout.visual_dim(); ++i) {
    const std::string& group = layout.groups()[groups[i]].name;
    const double error = std::abs(fast[i] - ref[i]);
    max_absolute[groups[i]] = std::max(max_absolute[groups[i]], error);
    if (ref[i] != 0)
      max_relative[groups[i]] = std::max(max_relative[groups[i]], error / std::abs(ref[i]));
    ASSERT_LE(error, relative_tolerance(group) * std::abs(ref[i]))
        << layout.feature_name(i) << " at " << width << "x" << height << ": " << fast[i]
        << " against " << ref[i];
    ++checked;
  }
  EXPECT_EQ(checked, layout.visual_dim());
  for (std::size_t g = 0; g < layout.groups().size(); ++g)
    if (layout.groups()[g].per_window)
      std::printf("%dx%d, %s: largest error relative %.3g, absolute %.3g\n", width, height,
                  layout.groups()[g].name.c_str(), max_relative[g], max_absolute[g]);
}

TEST(FeatureExtractor, MatchesSpecTranscriptionAt320x240) {
  expect_matches_reference(FeatureOptions{}, 320, 240);
}

TEST(FeatureExtractor, MatchesSpecTranscriptionAt640x360) {
  expect_matches_reference(FeatureOptions{}, 640, 360);
}

TEST(FeatureExtractor, MatchesSpecTranscriptionOnOddSizesAndGrids) {
  FeatureOptions o;
  o.grid_x = 7;
  o.grid_y = 4;
  expect_matches_reference(o, 333, 211);
  o.grid_x = 4;
  o.grid_y = 9;
  o.groups.laws = false;
  expect_matches_reference(o, 161, 243);
}

TEST(FeatureExtractor, LayoutSizes) {
  FeatureExtractor fx;
  EXPECT_EQ(fx.layout().dim(), 6099);
  const auto v = compute(fx, forest_like_frame(320, 240, 1));
  for (int i = 0; i < fx.layout().visual_dim(); ++i) ASSERT_TRUE(std::isfinite(v[i])) << i;
  // flight features are not the extractor's: left untouched
  EXPECT_EQ(v[6090], -1.0f);
  const auto v640 = compute(fx, forest_like_frame(640, 360, 1));
  EXPECT_EQ(v640.size(), 6099u);
}

TEST(FeatureExtractor, SwitchedOffGroupsCloseUp) {
  FeatureOptions o;
  o.groups.flow = false;
  o.groups.radon = false;
  FeatureExtractor fx(o);
  EXPECT_EQ(fx.layout().dim(), 105 * 23 + 9);
  const cv::Mat frame = forest_like_frame(320, 240, 2);
  const auto part = compute(fx, frame);
  FeatureExtractor full;
  const auto all = compute(full, frame);
  // structure tensor of window 7 sits at 7 * 23 in the reduced vector and 7 * 58 + 30 in the full
  for (int k = 0; k < 15; ++k) EXPECT_EQ(part[7 * 23 + k], all[7 * 58 + 30 + k]);
}

TEST(FeatureExtractor, SameInputSameBits) {
  const cv::Mat a = forest_like_frame(320, 240, 5), b = shifted(a, 2, 1);
  FeatureExtractor f1, f2;
  compute(f1, a);
  compute(f2, a);
  const auto v1 = compute(f1, b);
  const auto v2 = compute(f2, b);
  EXPECT_EQ(0, std::memcmp(v1.data(), v2.data(), v1.size() * sizeof(float)));
  // and after a reset, the first frame again has zero flow
  f1.reset();
  const auto v3 = compute(f1, b);
  EXPECT_EQ(v3[53 + 2], 0.0f);
  EXPECT_GT(v1[58 * 50 + 53 + 2], 0.0f);
}

TEST(FeatureExtractor, FirstFrameAndSizeChangeHaveZeroFlow) {
  FeatureExtractor fx;
  const auto first = compute(fx, forest_like_frame(320, 240, 1));
  for (int w = 0; w < 105; ++w)
    for (int k = 0; k < 5; ++k) ASSERT_EQ(first[w * 58 + 53 + k], 0.0f);
  const auto other = compute(fx, forest_like_frame(640, 360, 1));
  for (int w = 0; w < 105; ++w)
    for (int k = 0; k < 5; ++k) ASSERT_EQ(other[w * 58 + 53 + k], 0.0f);
}

TEST(FeatureExtractor, RecordsStageTimings) {
  FeatureExtractor fx;
  const cv::Mat a = forest_like_frame(320, 240, 1);
  compute(fx, a);
  compute(fx, shifted(a, 1, 0));
  const auto& t = fx.last_timings();
  EXPECT_GT(t.radon_s, 0.0);
  EXPECT_GT(t.structure_tensor_s, 0.0);
  EXPECT_GT(t.laws_s, 0.0);
  EXPECT_GT(t.flow_s, 0.0);
  EXPECT_GE(t.total_s, t.radon_s + t.structure_tensor_s + t.laws_s + t.flow_s);
}

TEST(FeatureExtractor, BadInputIsAClearError) {
  FeatureExtractor fx;
  std::vector<float> v(6099);
  EXPECT_THROW(fx.compute(cv::Mat(), v), Error);
  EXPECT_THROW(fx.compute(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), v), Error);
  EXPECT_THROW(fx.compute(cv::Mat(240, 320, CV_32FC3, cv::Scalar(0)), v), Error);
  EXPECT_THROW(fx.compute(cv::Mat(20, 20, CV_8UC3, cv::Scalar(0)), v), Error);
  std::vector<float> short_buffer(100);
  EXPECT_THROW(fx.compute(forest_like_frame(320, 240, 1), short_buffer), Error);
  FeatureOptions bad;
  bad.grid_x = 0;
  EXPECT_THROW(FeatureExtractor{bad}, Error);
  EXPECT_EQ(parse_flow_method("tvl1"), FlowMethod::tvl1);
  EXPECT_THROW(parse_flow_method("lucas"), Error);
}

TEST(FeatureExtractor, AlternativeFlowMethodsSeeTheShift) {
  for (FlowMethod m : {FlowMethod::farneback, FlowMethod::tvl1}) {
    FeatureOptions o;
    o.flow_method = m;
    FeatureExtractor fx(o);
    const cv::Mat a = forest_like_frame(320, 240, 8);
    compute(fx, a);
    const auto v = compute(fx, shifted(a, 2, 0));
    // mean flow magnitude over the inner windows
    double mean = 0;
    int n = 0;
    for (int wy = 1; wy < 6; ++wy)
      for (int wx = 1; wx < 14; ++wx, ++n) mean += v[(wy * 15 + wx) * 58 + 55];
    EXPECT_NEAR(mean / n, 2.0, 0.4) << to_string(m);
  }
}

}  // namespace
}  // namespace forestpilot
