#include "forestpilot/vision/radon.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstring>

#include "forestpilot/vision/simd.hpp"

namespace forestpilot {

int radon_bin(double s, double radius) {
  const int b = static_cast<int>(std::floor((s + radius) * kRadonBins / (2.0 * radius)));
  return std::clamp(b, 0, kRadonBins - 1);
}

namespace {

// A run of pixels of one bin: along a row (fixed = row, [begin, end) columns) or a column.
struct Run {
  int fixed;
  int begin;
  int end;
  int bin;
};

// The runs of `bins` (major x minor, row-major) along its minor axis, in major order.
std::vector<Run> runs_along(const std::vector<int>& bins, int major, int minor) {
  std::vector<Run> runs;
  for (int a = 0; a < major; ++a) {
    int start = 0;
    for (int b = 1; b <= minor; ++b)
      if (b == minor || bins[a * minor + b] != bins[a * minor + start]) {
        runs.push_back({a, start, b, bins[a * minor + start]});
        start = b;
      }
  }
  return runs;
}

// A box of pixels [row0, row1) x [col0, col1) of one bin.
struct Box {
  int row0, row1, col0, col1, bin;
};

// Runs along rows (or along columns, transposed) merged with identical runs of the next lines.
std::vector<Box> boxes_from_runs(const std::vector<Run>& runs, bool along_rows) {
  std::vector<Box> boxes;
  std::vector<bool> used(runs.size(), false);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (used[i]) continue;
    used[i] = true;
    int last_line = runs[i].fixed;
    // runs are sorted by line; look for the same [begin, end, bin) on the following lines
    for (std::size_t j = i + 1; j < runs.size() && runs[j].fixed <= last_line + 1; ++j)
      if (!used[j] && runs[j].fixed == last_line + 1 && runs[j].begin == runs[i].begin &&
          runs[j].end == runs[i].end && runs[j].bin == runs[i].bin) {
        used[j] = true;
        last_line = runs[j].fixed;
      }
    if (along_rows)
      boxes.push_back({runs[i].fixed, last_line + 1, runs[i].begin, runs[i].end, runs[i].bin});
    else
      boxes.push_back({runs[i].begin, runs[i].end, runs[i].fixed, last_line + 1, runs[i].bin});
  }
  return boxes;
}

}  // namespace

void RadonFeatures::prepare(const WindowGrid& grid) {
  grid_ = grid;
  const int w = grid.width, h = grid.height;
  const int W = grid.image_width, H = grid.image_height;
  const double cx = (w - 1) / 2.0, cy = (h - 1) / 2.0;
  const double radius = std::sqrt(double(w) * w + double(h) * h) / 2.0;
  for (auto& t : terms_) t.clear();

  std::vector<int> by_row(w * h), by_col(w * h);
  for (int k = 0; k < kRadonAngles; ++k) {
    const double theta = k * 12.0 * M_PI / 180.0;
    const double cos_t = std::cos(theta), sin_t = std::sin(theta);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int b = radon_bin((x - cx) * cos_t + (y - cy) * sin_t, radius);
        by_row[y * w + x] = b;
        by_col[x * h + y] = b;
      }
    const auto row_boxes = boxes_from_runs(runs_along(by_row, h, w), true);
    const auto col_boxes = boxes_from_runs(runs_along(by_col, w, h), false);
    // a box costs one lookup pair per row (row prefix sums) or per column (column prefix sums),
    // whichever is fewer; each angle takes the decomposition with fewer pairs
    auto cost = [](const std::vector<Box>& boxes) {
      int n = 0;
      for (const auto& b : boxes) n += std::min(b.row1 - b.row0, b.col1 - b.col0);
      return n;
    };
    for (const auto& b : cost(row_boxes) <= cost(col_boxes) ? row_boxes : col_boxes) {
      const int bin = k * kRadonBins + b.bin;
      if (b.row1 - b.row0 <= b.col1 - b.col0) {
        // gathered row prefix table: h x (w + 1) x kLanes; (y, x) = sum of row y over [0, x)
        for (int r = b.row0; r < b.row1; ++r)
          terms_[kRowPrefix].push_back(
              {(r * (w + 1) + b.col1) * kLanes, (r * (w + 1) + b.col0) * kLanes, bin});
      } else {
        // gathered column prefix table: w x (h + 1) x kLanes; (x, y) = sum of column x over [0, y)
        for (int c = b.col0; c < b.col1; ++c)
          terms_[kColumnPrefix].push_back(
              {(c * (h + 1) + b.row1) * kLanes, (c * (h + 1) + b.row0) * kLanes, bin});
      }
    }
  }
  // row prefix sums: H x (W + 1); column prefix sums, row-major: (H + 1) x W
  tables_[kRowPrefix].assign(static_cast<std::size_t>(H) * (W + 1), 0);
  tables_[kColumnPrefix].assign(static_cast<std::size_t>(H + 1) * W, 0);
  gathered_[kRowPrefix].assign(static_cast<std::size_t>(h) * (w + 1) * kLanes, 0);
  gathered_[kColumnPrefix].assign(static_cast<std::size_t>(w) * (h + 1) * kLanes, 0);
  lane_bins_.assign(kRadonAngles * kRadonBins * kLanes, 0);
}

namespace {

constexpr int kLaneCount = 16;

// all lanes as one GCC vector: the compiler lowers it to the widest registers of the kernel copy
typedef std::uint32_t Lanes __attribute__((vector_size(kLaneCount * sizeof(std::uint32_t))));

// b[l] += plus[l] - minus[l] over the lanes (unsigned: the difference of prefix sums is exact)
inline void add_lanes(std::int32_t* b, const std::uint32_t* plus, const std::uint32_t* minus) {
  Lanes vb, vp, vm;
  std::memcpy(&vb, b, sizeof(Lanes));
  std::memcpy(&vp, plus, sizeof(Lanes));
  std::memcpy(&vm, minus, sizeof(Lanes));
  vb += vp - vm;
  std::memcpy(b, &vb, sizeof(Lanes));
}

// bins[term.bin][lane] += table[term.plus + lane] - table[term.minus + lane] for every term
template <typename Term>
FORESTPILOT_PIXEL_KERNEL void sum_terms(const Term* terms, std::size_t count,
                                        const std::uint32_t* table, std::int32_t* bins) {
  for (std::size_t t = 0; t < count; ++t)
    add_lanes(bins + terms[t].bin * kLaneCount, table + terms[t].plus, table + terms[t].minus);
}

// next[x] = above[x] + src[x]: one row of column prefix sums from the one above
FORESTPILOT_PIXEL_KERNEL void column_prefix_row(const std::uint8_t* __restrict src,
                                                std::uint32_t* __restrict row, int n) {
  const std::uint32_t* above = row;
  std::uint32_t* next = row + n;
  for (int x = 0; x < n; ++x) next[x] = above[x] + src[x];
}

// dst[(r * n + c) * kLanes + l] = src[r * stride + origin[l] + c]: the lanes' windows side by side
FORESTPILOT_PIXEL_KERNEL void gather(const std::uint32_t* src, int stride, const int* origin,
                                     int rows, int n, std::uint32_t* __restrict dst) {
  constexpr int lanes = kLaneCount;
  for (int r = 0; r < rows; ++r) {
    const std::uint32_t* line = src + r * stride;
    for (int c = 0; c < n; ++c, dst += lanes)
      for (int l = 0; l < lanes; ++l) dst[l] = line[origin[l] + c];
  }
}

// dst[(c * rows + r) * kLanes + l] = src[r * stride + origin[l] + c]: the same, column-major
FORESTPILOT_PIXEL_KERNEL void gather_transposed(const std::uint32_t* src, int stride,
                                                const int* origin, int rows, int n,
                                                std::uint32_t* __restrict dst) {
  constexpr int lanes = kLaneCount;
  for (int r = 0; r < rows; ++r) {
    const std::uint32_t* line = src + r * stride;
    for (int c = 0; c < n; ++c) {
      std::uint32_t* out = dst + (c * rows + r) * lanes;
      for (int l = 0; l < lanes; ++l) out[l] = line[origin[l] + c];
    }
  }
}

}  // namespace

void RadonFeatures::compute(const cv::Mat& y, const WindowSlots& out) {
  assert(y.type() == CV_8UC1 && y.cols == grid_.image_width && y.rows == grid_.image_height);
  const int W = y.cols, H = y.rows;
  std::uint32_t* rowp = tables_[kRowPrefix].data();
  std::uint32_t* colp = tables_[kColumnPrefix].data();

  // prefix sums along rows, and down columns (row by row, so that it vectorizes); unsigned, so
  // differences stay exact even if a sum wraps
  for (int r = 0; r < H; ++r) {
    const std::uint8_t* src = y.ptr<std::uint8_t>(r);
    std::uint32_t* rp = rowp + r * (W + 1);
    std::uint32_t acc = 0;
    rp[0] = 0;
    for (int x = 0; x < W; ++x) {
      acc += src[x];
      rp[x + 1] = acc;
    }
  }
  if (!terms_[kColumnPrefix].empty()) {
    std::fill_n(colp, W, 0u);
    for (int r = 0; r < H; ++r)
      simd::run_kernel<column_prefix_row>(y.ptr<std::uint8_t>(r), colp + r * W, W);
  }

  const double scale = 1.0 / (255.0 * grid_.width * grid_.height);
  const int w = grid_.width, h = grid_.height;
  std::uint32_t* grow = gathered_[kRowPrefix].data();
  std::uint32_t* gcol = gathered_[kColumnPrefix].data();
  std::array<std::int32_t, kRadonAngles * kRadonBins> bins;
  for (int wy = 0; wy < grid_.ny; ++wy)
    for (int first = 0; first < grid_.nx; first += kLanes) {
      const int lanes = std::min(kLanes, grid_.nx - first);
      const int y0 = grid_.y0(wy);
      // the prefix sums of these windows side by side (unused lanes repeat the last window)
      int origin[kLanes];
      for (int l = 0; l < kLanes; ++l) origin[l] = grid_.x0(first + std::min(l, lanes - 1));
      simd::run_kernel<gather>(rowp + y0 * (W + 1), W + 1, origin, h, w + 1, grow);
      if (!terms_[kColumnPrefix].empty())
        simd::run_kernel<gather_transposed>(colp + y0 * W, W, origin, h + 1, w, gcol);
      std::fill(lane_bins_.begin(), lane_bins_.end(), 0);
      simd::run_kernel<sum_terms<Term>>(terms_[kRowPrefix].data(), terms_[kRowPrefix].size(), grow,
                                        lane_bins_.data());
      simd::run_kernel<sum_terms<Term>>(terms_[kColumnPrefix].data(), terms_[kColumnPrefix].size(),
                                        gcol, lane_bins_.data());

      for (int l = 0; l < lanes; ++l) {
        const int wx = first + l;
        for (int i = 0; i < kRadonAngles * kRadonBins; ++i) bins[i] = lane_bins_[i * kLanes + l];
        // the two largest bins per angle, larger first
        float* dst = out.at(wy * grid_.nx + wx);
        for (int k = 0; k < kRadonAngles; ++k) {
          const std::int32_t* b = &bins[k * kRadonBins];
          std::int32_t top = b[0], second = INT32_MIN;
          for (int i = 1; i < kRadonBins; ++i) {
            if (b[i] > top) {
              second = top;
              top = b[i];
            } else if (b[i] > second) {
              second = b[i];
            }
          }
          dst[2 * k] = static_cast<float>(top * scale);
          dst[2 * k + 1] = static_cast<float>(second * scale);
        }
      }
    }
}

}  // namespace forestpilot
