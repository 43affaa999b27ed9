// Radon transform statistics (30 per window), spec/features.md "radon".
//
// For each of 15 angles theta_k = 12k degrees, pixel (x, y) of a window (x right, y down, center
// (cx, cy) = ((w-1)/2, (h-1)/2)) projects to s = (x - cx) cos(theta) + (y - cy) sin(theta); the
// offsets [-R, R], R = sqrt(w^2 + h^2) / 2, are cut into 15 equal bins; a bin is the sum of Y over
// its pixels divided by the window's pixel count. Output per angle: the two largest bins, larger
// first: [theta_0 max, theta_0 second, theta_1 max, ...].
//
// How: every window has the same size, so which bin each pixel falls in is the same for all
// windows. prepare() turns each angle's bin map into runs of pixels along rows or along columns
// (whichever gives fewer), merged into boxes where consecutive runs repeat; compute() then sums a
// run with two lookups in the row or the column prefix sums of Y, all in
// exact integer arithmetic. A 40x60 window costs about 3500 lookups instead of 36000 pixel adds,
// and the windows of one grid row are done together: their prefix sums are gathered side by side
// (kLanes windows per lookup), so each lookup is one vector operation.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "forestpilot/vision/window_slots.hpp"
#include "forestpilot/vision/windows.hpp"

namespace forestpilot {

inline constexpr int kRadonAngles = 15;
inline constexpr int kRadonBins = 15;

// Bin of offset s in [-R, R] cut into kRadonBins equal bins (clamped to the ends).
int radon_bin(double s, double radius);

class RadonFeatures {
 public:
  // Precomputes the runs for the grid's window size (allocates; call when the size changes).
  void prepare(const WindowGrid& grid);
  // y: the frame's Y plane, CV_8UC1 of the grid's image size.
  void compute(const cv::Mat& y, const WindowSlots& out);

 private:
  // windows summed side by side in one pass over the terms
  static constexpr int kLanes = 16;  // kLaneCount in radon.cpp
  // sum over a run = table[plus] - table[minus] (window-relative), added to bins[bin]
  struct Term {
    std::int32_t plus;
    std::int32_t minus;
    std::int32_t bin;  // angle * kRadonBins + bin
  };
  enum Table { kRowPrefix = 0, kColumnPrefix = 1, kTables = 2 };

  WindowGrid grid_;
  // terms index the gathered tables (offsets times kLanes)
  std::vector<Term> terms_[kTables];
  std::vector<std::uint32_t> tables_[kTables];  // of the whole image
  std::vector<std::uint32_t> gathered_[2];      // row and column prefix sums of kLanes windows
  std::vector<std::int32_t> lane_bins_;         // kRadonAngles * kRadonBins x kLanes
};

}  // namespace forestpilot
