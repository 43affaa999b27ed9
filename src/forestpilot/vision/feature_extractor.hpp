// The feature extractor: camera frame -> the visual part of the feature vector.
//
// One call per camera frame computes, for every window of the grid (windows.hpp), the groups of
// spec/features.md that the options select: radon (30), structure_tensor (15), laws (8) and flow
// (5), written in layout order into a caller-owned buffer. The flight features (command history,
// drift, yaw deviation) follow in the same vector; they are written by control/flight_features.hpp.
//
// Cost: one pass of each group over the frame; per-window sums come from cell sums (windows overlap
// by half, so every sum is shared) and the radon transform from row prefix sums, so the cost does
// not grow with the overlap. After the first frame of a given size nothing is allocated by this
// class (OpenCV's optical flow aside). Not thread-safe: use one extractor per thread.
#pragma once

#include <memory>
#include <opencv2/core/mat.hpp>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/core/validity.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

enum class FlowMethod {
  dis_ultrafast,  // OpenCV DISOpticalFlow, PRESET_ULTRAFAST, default parameters (default)
  farneback,      // OpenCV calcOpticalFlowFarneback, OpenCV's example parameters
  tvl1,           // OpenCV contrib optflow::DualTVL1OpticalFlow, default parameters
};

// "dis", "farneback", "tvl1" <-> FlowMethod; parse throws forestpilot::Error naming `option`.
FlowMethod parse_flow_method(const std::string& text, const std::string& option = "--flow");
std::string to_string(FlowMethod method);

struct FeatureOptions {
  int grid_x = 15;        // windows across
  int grid_y = 7;         // windows down
  GroupSelection groups;  // which groups the vector holds (all by default)
  FlowMethod flow_method = FlowMethod::dis_ultrafast;
  // Beyond the paper (layout.hpp, docs/beyond.md), off by default. The extractor computes the
  // visual groups only; these groups are written by control/ (SpineFeatures) each step.
  std::vector<double> memory_s;  // time constants of the memory of recent frames (s), increasing
  double lookahead_s = 0.0;      // latency compensation: flight features this far ahead (s)

  // The layout these options produce (visual, flight, then the groups beyond the paper).
  FeatureLayout layout() const;
  // The offending field and why, when the options cannot work.
  Validity is_valid() const;
};

// Seconds spent per stage in the last compute() call.
struct FeatureTimings {
  double color_s = 0.0;  // BGR -> YCrCb
  double radon_s = 0.0;
  double structure_tensor_s = 0.0;
  double laws_s = 0.0;
  double flow_s = 0.0;
  double total_s = 0.0;
};

class FeatureExtractor {
 public:
  // Throws forestpilot::Error when the options are invalid.
  explicit FeatureExtractor(const FeatureOptions& options = {});
  ~FeatureExtractor();
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;

  const FeatureOptions& options() const;
  const FeatureLayout& layout() const;

  // Computes the visual features of `bgr` (8-bit, 3 channels, BGR) into
  // out[0, layout().visual_dim()); `out` must hold at least that many values. Flow is measured from
  // the previous frame given to this extractor; the first frame after construction or reset(), or a
  // frame of another size than the previous one, has zero flow. Throws forestpilot::Error for a
  // frame of the wrong type, one too small for the grid, or a wrong-sized `out`.
  void compute(const cv::Mat& bgr, std::span<float> out);

  // Start of a new flight: the next frame has zero flow.
  void reset();

  const FeatureTimings& last_timings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace forestpilot
