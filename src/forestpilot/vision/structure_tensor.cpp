#include "forestpilot/vision/structure_tensor.hpp"

#include <cassert>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "forestpilot/vision/simd.hpp"

namespace forestpilot {
namespace {

// atan(a) for a in [0, 1]: reduction to [0, tan(pi/8)] and an odd polynomial (float accuracy).
inline float atan_unit(float a) {
  const bool reduce = a > 0.41421356f;  // tan(pi / 8)
  const float x = reduce ? (a - 1.0f) / (a + 1.0f) : a;
  const float z = x * x;
  const float p = (((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z -
                   3.33329491539e-1f) *
                      z * x +
                  x;
  return reduce ? p + 0.78539816f : p;
}

// the body of tensor_bin(), inlined into the per-pixel loop
inline int orientation_bin(float u, float v) {
  // angle of (u, v) in [0, 2 pi): octant reduction to atan on [0, 1]
  const float au = std::fabs(u), av = std::fabs(v);
  const float mx = au > av ? au : av, mn = au > av ? av : au;
  const float a = mn / (mx > 0.0f ? mx : 1.0f);  // 0 / 1 when both are 0
  float t = atan_unit(a);
  t = av > au ? 1.57079633f - t : t;  // first quadrant angle
  t = u < 0.0f ? 3.14159265f - t : t;
  t = v < 0.0f ? 6.28318531f - t : t;
  // a tiny negative v with u > 0 rounds t up to 2 pi: phi just below pi, the last bin
  const int bin = static_cast<int>(t * (kTensorBins / 6.28318531f));
  return bin < kTensorBins ? bin : kTensorBins - 1;
}

}  // namespace

int tensor_bin(float u, float v) {
  return orientation_bin(u, v);
}

namespace {

// BORDER_REFLECT_101 index, also for borders wider than the image
inline int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * n - 2 - i;
  return i;
}

// out[x] = the 9-tap Gaussian down column x of the rows q[0..8]
FORESTPILOT_PIXEL_KERNEL
void column_blur(const float* const* q, const float* g, int n, float* __restrict out) {
  const float* __restrict q0 = q[0];
  const float* __restrict q1 = q[1];
  const float* __restrict q2 = q[2];
  const float* __restrict q3 = q[3];
  const float* __restrict q4 = q[4];
  const float* __restrict q5 = q[5];
  const float* __restrict q6 = q[6];
  const float* __restrict q7 = q[7];
  const float* __restrict q8 = q[8];
  const float g0 = g[0], g1 = g[1], g2 = g[2], g3 = g[3], g4 = g[4];
  for (int x = 0; x < n; ++x)
    out[x] = g4 * q4[x] + g3 * (q3[x] + q5[x]) + g2 * (q2[x] + q6[x]) + g1 * (q1[x] + q7[x]) +
             g0 * (q0[x] + q8[x]);
}

// l1[x] and the orientation bin of the tensor [a b; b c] at every x
FORESTPILOT_PIXEL_KERNEL
void eigen_row(const float* __restrict ja, const float* __restrict jb, const float* __restrict jc,
               int n, float* __restrict l1, std::int32_t* __restrict bins) {
  for (int x = 0; x < n; ++x) {
    const float a = ja[x], b = jb[x], c = jc[x];
    const float half_diff = 0.5f * (a - c);
    l1[x] = 0.5f * (a + c) + std::sqrt(half_diff * half_diff + b * b);
    bins[x] = orientation_bin(a - c, 2.0f * b);
  }
}

// one image row: the tensor products of the integer Sobel gradients (`smooth`: [1 2 1] down the
// column, `diff`: [-1 0 1] down the column), then the Gaussian `g` along the row into dst[c]
FORESTPILOT_PIXEL_KERNEL
void tensor_row(const std::int16_t* __restrict smooth, const std::int16_t* __restrict diff, int n,
                float scale, const float* g, float* const* padded, float* const* dst) {
  float* __restrict pxx = padded[0] + 4;
  float* __restrict pxy = padded[1] + 4;
  float* __restrict pyy = padded[2] + 4;
  auto products = [&](int x, int xl, int xr) {
    const float gx = static_cast<float>(smooth[xr] - smooth[xl]);
    const float gy = static_cast<float>(diff[xl] + 2 * diff[x] + diff[xr]);
    pxx[x] = gx * gx * scale;
    pxy[x] = gx * gy * scale;
    pyy[x] = gy * gy * scale;
  };
  products(0, reflect101(-1, n), reflect101(1, n));
  for (int x = 1; x < n - 1; ++x) {
    const float gx = static_cast<float>(smooth[x + 1] - smooth[x - 1]);
    const float gy = static_cast<float>(diff[x - 1] + 2 * diff[x] + diff[x + 1]);
    pxx[x] = gx * gx * scale;
    pxy[x] = gx * gy * scale;
    pyy[x] = gy * gy * scale;
  }
  if (n > 1) products(n - 1, reflect101(n - 2, n), reflect101(n, n));
  for (int c = 0; c < 3; ++c) {
    float* __restrict p = padded[c] + 4;
    for (int i = 1; i <= 4; ++i) {
      p[-i] = p[reflect101(-i, n)];
      p[n - 1 + i] = p[reflect101(n - 1 + i, n)];
    }
    float* __restrict out = dst[c];
    for (int x = 0; x < n; ++x)
      out[x] = g[4] * p[x] + g[3] * (p[x - 1] + p[x + 1]) + g[2] * (p[x - 2] + p[x + 2]) +
               g[1] * (p[x - 3] + p[x + 3]) + g[0] * (p[x - 4] + p[x + 4]);
  }
}

// Sobel's passes down the columns for one row: [1 2 1] into smooth, [-1 0 1] into diff
FORESTPILOT_PIXEL_KERNEL
void sobel_columns(const std::uint8_t* __restrict up, const std::uint8_t* __restrict mid,
                   const std::uint8_t* __restrict down, int n, std::int16_t* __restrict smooth,
                   std::int16_t* __restrict diff) {
  for (int x = 0; x < n; ++x) {
    smooth[x] = static_cast<std::int16_t>(up[x] + 2 * mid[x] + down[x]);
    diff[x] = static_cast<std::int16_t>(down[x] - up[x]);
  }
}

}  // namespace

void StructureTensorFeatures::prepare(const WindowGrid& grid) {
  grid_ = grid;
  cells_ = make_cell_grid(grid);
  const int W = grid.image_width, H = grid.image_height;
  // GaussianBlur with ksize (0, 0) and sigma 1 on float images uses this 9-tap kernel
  const cv::Mat k = cv::getGaussianKernel(9, 1.0, CV_32F);
  for (int i = 0; i < 9; ++i) kernel_[i] = k.at<float>(i);
  for (auto& plane : row_blurred_) plane.assign(static_cast<std::size_t>(W) * H, 0.0f);
  for (auto& p : padded_) p.assign(W + 8, 0.0f);
  smooth_.assign(W, 0);
  diff_.assign(W, 0);
  for (auto& c : column_) c.assign(W, 0.0f);
  l1_row_.assign(W, 0.0f);
  bin_row_.assign(W, 0);
  cell_sums_.assign(static_cast<std::size_t>(cells_.count()) * kTensorBins, 0.0);
}

void StructureTensorFeatures::compute(const cv::Mat& y, const WindowSlots& out) {
  assert(y.type() == CV_8UC1 && y.cols == grid_.image_width && y.rows == grid_.image_height);
  const int W = y.cols, H = y.rows;
  // Sobel with scale 1/8 on Y / 255, squared: products of integer gradients times this
  const float product_scale = 1.0f / (8.0f * 255.0f * 8.0f * 255.0f);
  const float* g = kernel_;

  // pass 1, per row: integer Sobel, tensor products, Gaussian along the row
  std::int16_t* __restrict smooth = smooth_.data();
  std::int16_t* __restrict diff = diff_.data();
  for (int r = 0; r < H; ++r) {
    const std::uint8_t* up = y.ptr<std::uint8_t>(reflect101(r - 1, H));
    const std::uint8_t* mid = y.ptr<std::uint8_t>(r);
    const std::uint8_t* down = y.ptr<std::uint8_t>(reflect101(r + 1, H));
    simd::run_kernel<sobel_columns>(up, mid, down, W, smooth, diff);
    float* padded[3] = {padded_[0].data(), padded_[1].data(), padded_[2].data()};
    float* dst[3];
    for (int c = 0; c < 3; ++c) dst[c] = row_blurred_[c].data() + static_cast<std::size_t>(r) * W;
    simd::run_kernel<tensor_row>(smooth, diff, W, product_scale, g, padded, dst);
  }

  // pass 2, per covered row: Gaussian down the columns, eigenvalue and bin, cell sums
  std::fill(cell_sums_.begin(), cell_sums_.end(), 0.0);
  const auto& xb = cells_.x.bounds;
  const int covered_x = xb.back();
  float* __restrict l1 = l1_row_.data();
  std::int32_t* __restrict bins = bin_row_.data();
  for (int cy = 0; cy < cells_.rows(); ++cy)
    for (int r = cells_.y.bounds[cy]; r < cells_.y.bounds[cy + 1]; ++r) {
      for (int c = 0; c < 3; ++c) {
        const float* q[9];
        for (int k = 0; k < 9; ++k)
          q[k] = row_blurred_[c].data() + static_cast<std::size_t>(reflect101(r + k - 4, H)) * W;
        simd::run_kernel<column_blur>(q, g, covered_x, column_[c].data());
      }
      simd::run_kernel<eigen_row>(column_[0].data(), column_[1].data(), column_[2].data(),
                                  covered_x, l1, bins);
      double* row_cells = &cell_sums_[static_cast<std::size_t>(cy) * cells_.cols() * kTensorBins];
      for (int cx = 0; cx < cells_.cols(); ++cx) {
        double* sums = row_cells + cx * kTensorBins;
        for (int x = xb[cx]; x < xb[cx + 1]; ++x) sums[bins[x]] += l1[x];
      }
    }
  // windows: sums of their cells over the pixel count
  const double inv_pixels = 1.0 / (static_cast<double>(grid_.width) * grid_.height);
  for (int wy = 0; wy < grid_.ny; ++wy)
    for (int wx = 0; wx < grid_.nx; ++wx) {
      double acc[kTensorBins] = {};
      for (int cy = cells_.y.first[wy]; cy < cells_.y.last[wy]; ++cy)
        for (int cx = cells_.x.first[wx]; cx < cells_.x.last[wx]; ++cx) {
          const double* sums =
              &cell_sums_[(static_cast<std::size_t>(cy) * cells_.cols() + cx) * kTensorBins];
          for (int k = 0; k < kTensorBins; ++k) acc[k] += sums[k];
        }
      float* dst = out.at(wy * grid_.nx + wx);
      for (int k = 0; k < kTensorBins; ++k) dst[k] = static_cast<float>(acc[k] * inv_pixels);
    }
}

}  // namespace forestpilot
