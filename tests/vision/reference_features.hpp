// A direct, slow transcription of spec/features.md for the tests: per pixel, per window, in double
// where the spec allows, with OpenCV only where the spec names it. The fast extractor must agree
// with it to float precision.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "forestpilot/vision/feature_extractor.hpp"

namespace forestpilot::testing {

// Visual features of `bgr` in the layout of `options` (flow from `previous` when non-empty).
std::vector<double> reference_visual_features(const cv::Mat& bgr, const cv::Mat& previous,
                                              const FeatureOptions& options);

}  // namespace forestpilot::testing
