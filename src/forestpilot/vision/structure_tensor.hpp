// Structure tensor histograms (15 per window), spec/features.md "structure_tensor".
//
// Gradients of Y in [0, 1] (OpenCV Sobel, ksize 3, scale 1/8, BORDER_REFLECT_101), tensor
// J = G_sigma * [Ix^2, IxIy; IxIy, Iy^2] with a Gaussian of sigma 1 px (OpenCV GaussianBlur, ksize
// (0, 0)). Per pixel: the larger eigenvalue l1 and the orientation of its eigenvector
// phi = atan2(2 Jxy, Jxx - Jyy) / 2 in [0, pi), bin floor(15 phi / pi). A window's value per bin is
// the sum of l1 over its pixels in that bin divided by its pixel count.
//
// How: the same operations as the OpenCV calls, fused: an integer Sobel on the 8-bit plane (exact),
// the tensor products in float, the 9-tap Gaussian as a row pass into a buffer and a column pass
// that feeds eigenvalues and orientation bins straight into per-cell sums (cells.hpp, in double).
// Agrees with the OpenCV pipeline to float rounding (tests/vision/reference_features.cpp).
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "forestpilot/vision/cells.hpp"
#include "forestpilot/vision/window_slots.hpp"

namespace forestpilot {

inline constexpr int kTensorBins = 15;

// Orientation bin of the doubled angle atan2(v, u) (u = Jxx - Jyy, v = 2 Jxy), in [0, 15).
// Branch-free and vectorizable; agrees with floor(15 * phi / pi) computed with std::atan2 except
// within about 1e-6 rad of a bin edge.
int tensor_bin(float u, float v);

class StructureTensorFeatures {
 public:
  void prepare(const WindowGrid& grid);
  // y: the frame's Y plane, CV_8UC1.
  void compute(const cv::Mat& y, const WindowSlots& out);

 private:
  WindowGrid grid_;
  CellGrid cells_;
  float kernel_[9] = {};  // OpenCV's Gaussian kernel for sigma 1 (9 taps)
  // tensor products blurred along rows: planes Jxx, Jxy, Jyy of H x W floats
  std::vector<float> row_blurred_[3];
  std::vector<float> padded_[3];  // one row of products with 4 reflected pixels each side
  std::vector<std::int16_t> smooth_, diff_;  // Sobel's vertical passes of one row
  std::vector<float> column_[3];             // one output row of the smoothed Jxx, Jxy, Jyy
  std::vector<float> l1_row_;
  std::vector<std::int32_t> bin_row_;
  std::vector<double> cell_sums_;  // cells x kTensorBins
};

}  // namespace forestpilot
