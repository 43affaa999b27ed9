#include "forestpilot/vision/laws.hpp"

#include <cassert>
#include <cstdlib>

#include "forestpilot/vision/simd.hpp"

namespace forestpilot {
namespace {

// BORDER_REFLECT_101 index for n >= 2: -1 -> 1, n -> n - 2
inline int reflect101(int i, int n) {
  return i < 0 ? -i : (i >= n ? 2 * n - 2 - i : i);
}

// L3, E3, S3 along a row of 8-bit values, reflected at the ends
FORESTPILOT_PIXEL_KERNEL
void filter_row(const std::uint8_t* p, int n, std::int16_t* l, std::int16_t* e, std::int16_t* s) {
  auto at = [&](int i) { return static_cast<std::int16_t>(p[reflect101(i, n)]); };
  l[0] = static_cast<std::int16_t>(at(-1) + 2 * at(0) + at(1));
  e[0] = static_cast<std::int16_t>(at(1) - at(-1));
  s[0] = static_cast<std::int16_t>(2 * at(0) - at(-1) - at(1));
  for (int x = 1; x < n - 1; ++x) {
    const std::int16_t a = p[x - 1], b = p[x], c = p[x + 1];
    l[x] = static_cast<std::int16_t>(a + 2 * b + c);
    e[x] = static_cast<std::int16_t>(c - a);
    s[x] = static_cast<std::int16_t>(2 * b - a - c);
  }
  const int x = n - 1;
  l[x] = static_cast<std::int16_t>(at(x - 1) + 2 * at(x) + at(x + 1));
  e[x] = static_cast<std::int16_t>(at(x + 1) - at(x - 1));
  s[x] = static_cast<std::int16_t>(2 * at(x) - at(x - 1) - at(x + 1));
}

// adds the eight magnitudes of the spec's order for one output row to the column sums `acc` (8
// rows), from the three horizontally filtered rows around it (AB = A^T B): `in` holds L, E, S of Y
// and L of Cr and Cb, each for the rows up, mid and down (15 rows); int16 arithmetic throughout
// (every response fits), so the loop runs on 8 or 16 pixels per instruction
FORESTPILOT_PIXEL_KERNEL
void accumulate_magnitudes(const std::int16_t* const* in, std::int32_t* const* acc, int n) {
  const std::int16_t *lu = in[0], *lm = in[1], *ld = in[2];
  const std::int16_t *eu = in[3], *em = in[4], *ed = in[5];
  const std::int16_t *su = in[6], *sm = in[7], *sd = in[8];
  const std::int16_t *cru = in[9], *crm = in[10], *crd = in[11];
  const std::int16_t *cbu = in[12], *cbm = in[13], *cbd = in[14];
  std::int32_t *a_ll = acc[0], *a_cr = acc[1], *a_cb = acc[2], *a_le = acc[3], *a_ls = acc[4],
               *a_ee = acc[5], *a_es = acc[6], *a_ss = acc[7];
  auto mag = [](int v) { return static_cast<std::int16_t>(v < 0 ? -v : v); };
  // the rows never overlap: without this GCC gives up on the pointer alias checks
#if defined(__clang__)
#pragma clang loop vectorize(assume_safety)
#else
#pragma GCC ivdep
#endif
  for (int x = 0; x < n; ++x) {
    a_ll[x] += mag(lu[x] + 2 * lm[x] + ld[x]);
    a_cr[x] += mag(cru[x] + 2 * crm[x] + crd[x]);
    a_cb[x] += mag(cbu[x] + 2 * cbm[x] + cbd[x]);
    a_le[x] += mag(eu[x] + 2 * em[x] + ed[x]) + mag(ld[x] - lu[x]);
    a_ls[x] += mag(su[x] + 2 * sm[x] + sd[x]) + mag(2 * lm[x] - lu[x] - ld[x]);
    a_ee[x] += mag(ed[x] - eu[x]);
    a_es[x] += mag(sd[x] - su[x]) + mag(2 * em[x] - eu[x] - ed[x]);
    a_ss[x] += mag(2 * sm[x] - su[x] - sd[x]);
  }
}

}  // namespace

void LawsFeatures::accumulate_row(const Horizontal& up, const Horizontal& mid,
                                  const Horizontal& down, int n) {
  const std::int16_t* in[15] = {up.l.data(),    mid.l.data(),    down.l.data(),   up.e.data(),
                                mid.e.data(),   down.e.data(),   up.s.data(),     mid.s.data(),
                                down.s.data(),  up.l_cr.data(),  mid.l_cr.data(), down.l_cr.data(),
                                up.l_cb.data(), mid.l_cb.data(), down.l_cb.data()};
  std::int32_t* acc[kLawsValues];
  for (int k = 0; k < kLawsValues; ++k) acc[k] = column_sums_[k].data();
  simd::run_kernel<accumulate_magnitudes>(in, acc, n);
}

void LawsFeatures::prepare(const WindowGrid& grid) {
  grid_ = grid;
  cells_ = make_cell_grid(grid);
  const int W = grid.image_width;
  for (auto& h : cache_) {
    h.row = -1;
    for (auto* v : {&h.l, &h.e, &h.s, &h.l_cr, &h.l_cb}) v->assign(W, 0);
  }
  for (auto& c : column_sums_) c.assign(W, 0);
  scratch_e_.assign(W, 0);
  scratch_s_.assign(W, 0);
  cell_sums_.assign(static_cast<std::size_t>(cells_.count()) * kLawsValues, 0);
}

const LawsFeatures::Horizontal& LawsFeatures::horizontal(const cv::Mat& y, const cv::Mat& cr,
                                                         const cv::Mat& cb, int row) {
  Horizontal& h = cache_[row % 3];
  if (h.row == row) return h;
  const int W = y.cols;
  simd::run_kernel<filter_row>(y.ptr<std::uint8_t>(row), W, h.l.data(), h.e.data(), h.s.data());
  // only L is needed for the colour planes; their E and S go to scratch
  simd::run_kernel<filter_row>(cr.ptr<std::uint8_t>(row), W, h.l_cr.data(), scratch_e_.data(),
                               scratch_s_.data());
  simd::run_kernel<filter_row>(cb.ptr<std::uint8_t>(row), W, h.l_cb.data(), scratch_e_.data(),
                               scratch_s_.data());
  h.row = row;
  return h;
}

void LawsFeatures::compute(const cv::Mat& y, const cv::Mat& cr, const cv::Mat& cb,
                           const WindowSlots& out) {
  assert(y.type() == CV_8UC1 && y.cols == grid_.image_width && y.rows == grid_.image_height);
  const int H = y.rows;
  for (auto& h : cache_) h.row = -1;
  const auto& xb = cells_.x.bounds;
  const int covered_x = xb.back();

  for (int cy = 0; cy < cells_.rows(); ++cy) {
    // column sums over the cell row's pixel rows, then one reduction per cell
    for (auto& c : column_sums_) std::fill(c.begin(), c.begin() + covered_x, 0);
    for (int r = cells_.y.bounds[cy]; r < cells_.y.bounds[cy + 1]; ++r) {
      const Horizontal& up = horizontal(y, cr, cb, reflect101(r - 1, H));
      const Horizontal& mid = horizontal(y, cr, cb, r);
      const Horizontal& down = horizontal(y, cr, cb, reflect101(r + 1, H));
      accumulate_row(up, mid, down, covered_x);
    }
    std::int64_t* row_cells =
        &cell_sums_[static_cast<std::size_t>(cy) * cells_.cols() * kLawsValues];
    for (int k = 0; k < kLawsValues; ++k) {
      const std::int32_t* c = column_sums_[k].data();
      for (int cx = 0; cx < cells_.cols(); ++cx) {
        std::int64_t acc = 0;
        for (int x = xb[cx]; x < xb[cx + 1]; ++x) acc += c[x];
        row_cells[cx * kLawsValues + k] = acc;
      }
    }
  }

  // windows: sums of their cells, scaled to the spec's units ([0, 1] channels, LL / 16, pairs / 2)
  const double pixels = static_cast<double>(grid_.width) * grid_.height;
  const double scale[kLawsValues] = {1.0 / (16 * 255.0), 1.0 / (16 * 255.0), 1.0 / (16 * 255.0),
                                     1.0 / (2 * 255.0),  1.0 / (2 * 255.0),  1.0 / 255.0,
                                     1.0 / (2 * 255.0),  1.0 / 255.0};
  for (int wy = 0; wy < grid_.ny; ++wy)
    for (int wx = 0; wx < grid_.nx; ++wx) {
      std::int64_t acc[kLawsValues] = {};
      for (int cy = cells_.y.first[wy]; cy < cells_.y.last[wy]; ++cy)
        for (int cx = cells_.x.first[wx]; cx < cells_.x.last[wx]; ++cx) {
          const std::int64_t* sums =
              &cell_sums_[(static_cast<std::size_t>(cy) * cells_.cols() + cx) * kLawsValues];
          for (int k = 0; k < kLawsValues; ++k) acc[k] += sums[k];
        }
      float* dst = out.at(wy * grid_.nx + wx);
      for (int k = 0; k < kLawsValues; ++k)
        dst[k] = static_cast<float>(static_cast<double>(acc[k]) * scale[k] / pixels);
    }
}

}  // namespace forestpilot
