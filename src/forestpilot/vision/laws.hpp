// Laws' texture energies (8 per window), spec/features.md "laws".
//
// 1-D masks L3 = [1 2 1], E3 = [-1 0 1], S3 = [-1 2 -1]; 2-D mask AB = A^T B (A vertical, B
// horizontal). The six masks are the unordered pairs LL, LE, LS, EE, ES, SS; a mixed pair's
// response is (|I * AB| + |I * BA|) / 2 and LL is divided by 16. Filtering over the whole image
// with BORDER_REFLECT_101. Output per window: the mean of |LL * Y|, |LL * Cr|, |LL * Cb|, then of
// LE, LS, EE, ES, SS on Y (channels in [0, 1]).
//
// How: one fused pass over the 8-bit planes computes the nine responses of Y and LL of Cr and Cb
// in exact integer arithmetic (the masks are integer), and sums their magnitudes per cell.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "forestpilot/vision/cells.hpp"
#include "forestpilot/vision/window_slots.hpp"

namespace forestpilot {

inline constexpr int kLawsValues = 8;

class LawsFeatures {
 public:
  void prepare(const WindowGrid& grid);
  // y, cr, cb: the frame's planes, CV_8UC1 each.
  void compute(const cv::Mat& y, const cv::Mat& cr, const cv::Mat& cb, const WindowSlots& out);

 private:
  // horizontal responses of one source row: L, E, S of Y and L of Cr and Cb
  struct Horizontal {
    int row = -1;
    std::vector<std::int16_t> l, e, s, l_cr, l_cb;
  };
  const Horizontal& horizontal(const cv::Mat& y, const cv::Mat& cr, const cv::Mat& cb, int row);
  void accumulate_row(const Horizontal& up, const Horizontal& mid, const Horizontal& down, int n);

  WindowGrid grid_;
  CellGrid cells_;
  Horizontal cache_[3];
  std::vector<std::int32_t> column_sums_[kLawsValues];  // magnitudes summed down a cell row
  std::vector<std::int16_t> scratch_e_, scratch_s_;
  std::vector<std::int64_t> cell_sums_;  // cells x kLawsValues
};

}  // namespace forestpilot
