// Optical flow statistics (5 per window), spec/features.md "flow".
//
// Dense flow from the previous frame's Y to this frame's Y (8-bit), by default OpenCV's
// DISOpticalFlow with PRESET_ULTRAFAST and its default parameters; Farneback and TV-L1 (as in the
// paper) are options. Per window: min |f|, max |f|, mean |f|, population std of fx and of fy, in
// pixels per frame. The first frame of a flight, or a frame whose size differs from the previous
// one, has zero flow.
#pragma once

#include <opencv2/core/mat.hpp>
#include <opencv2/video/tracking.hpp>
#include <vector>

#include "forestpilot/vision/cells.hpp"
#include "forestpilot/vision/feature_extractor.hpp"
#include "forestpilot/vision/window_slots.hpp"

namespace forestpilot {

inline constexpr int kFlowValues = 5;

class FlowFeatures {
 public:
  explicit FlowFeatures(FlowMethod method);
  void prepare(const WindowGrid& grid);
  // Flow from the previous call's y (if any, and of the same size) to this y (CV_8UC1).
  void compute(const cv::Mat& y, const WindowSlots& out);
  // Forget the previous frame: the next compute() has zero flow.
  void reset() { has_previous_ = false; }
  // The last dense flow field (CV_32FC2), or empty before the first frame with a predecessor.
  const cv::Mat& field() const { return flow_; }

 private:
  struct CellStats {
    float min_mag, max_mag;
    double sum_mag, sum_fx, sum_fx2, sum_fy, sum_fy2;
  };
  void estimate(const cv::Mat& previous, const cv::Mat& current);

  FlowMethod method_;
  cv::Ptr<cv::DenseOpticalFlow> estimator_;
  WindowGrid grid_;
  CellGrid cells_;
  cv::Mat previous_, flow_;
  bool has_previous_ = false;
  std::vector<CellStats> cell_stats_;
};

}  // namespace forestpilot
