#include "forestpilot/vision/flow.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <opencv2/optflow.hpp>

namespace forestpilot {

FlowFeatures::FlowFeatures(FlowMethod method) : method_(method) {
  switch (method_) {
    case FlowMethod::dis_ultrafast:
      estimator_ = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_ULTRAFAST);
      break;
    case FlowMethod::farneback:
      // OpenCV's sample parameters: pyramid scale 0.5, 3 levels, 15 px window, 3 iterations
      estimator_ = cv::FarnebackOpticalFlow::create(3, 0.5, false, 15, 3, 5, 1.2, 0);
      break;
    case FlowMethod::tvl1:
      estimator_ = cv::optflow::DualTVL1OpticalFlow::create();
      break;
  }
}

void FlowFeatures::prepare(const WindowGrid& grid) {
  grid_ = grid;
  cells_ = make_cell_grid(grid);
  cell_stats_.assign(cells_.count(), CellStats{});
  has_previous_ = false;
}

void FlowFeatures::estimate(const cv::Mat& previous, const cv::Mat& current) {
  estimator_->calc(previous, current, flow_);
}

void FlowFeatures::compute(const cv::Mat& y, const WindowSlots& out) {
  assert(y.type() == CV_8UC1 && y.cols == grid_.image_width && y.rows == grid_.image_height);
  const bool have_flow = has_previous_ && previous_.size() == y.size();
  if (have_flow) estimate(previous_, y);
  y.copyTo(previous_);
  has_previous_ = true;

  if (!have_flow) {
    for (int w = 0; w < grid_.count(); ++w) std::fill_n(out.at(w), kFlowValues, 0.0f);
    return;
  }

  // per cell: magnitude range and first and second moments of the components
  const auto& xb = cells_.x.bounds;
  for (auto& c : cell_stats_)
    c = {std::numeric_limits<float>::max(), 0.0f, 0.0, 0.0, 0.0, 0.0, 0.0};
  for (int cy = 0; cy < cells_.rows(); ++cy)
    for (int r = cells_.y.bounds[cy]; r < cells_.y.bounds[cy + 1]; ++r) {
      const cv::Vec2f* f = flow_.ptr<cv::Vec2f>(r);
      for (int cx = 0; cx < cells_.cols(); ++cx) {
        CellStats& c = cell_stats_[cy * cells_.cols() + cx];
        float mn = c.min_mag, mx = c.max_mag;
        double sm = 0, sx = 0, sx2 = 0, sy = 0, sy2 = 0;
        for (int x = xb[cx]; x < xb[cx + 1]; ++x) {
          const float fx = f[x][0], fy = f[x][1];
          const float mag = std::sqrt(fx * fx + fy * fy);
          mn = std::min(mn, mag);
          mx = std::max(mx, mag);
          sm += mag;
          sx += fx;
          sx2 += double(fx) * fx;
          sy += fy;
          sy2 += double(fy) * fy;
        }
        c.min_mag = mn;
        c.max_mag = mx;
        c.sum_mag += sm;
        c.sum_fx += sx;
        c.sum_fx2 += sx2;
        c.sum_fy += sy;
        c.sum_fy2 += sy2;
      }
    }

  const double n = static_cast<double>(grid_.width) * grid_.height;
  for (int wy = 0; wy < grid_.ny; ++wy)
    for (int wx = 0; wx < grid_.nx; ++wx) {
      float mn = std::numeric_limits<float>::max(), mx = 0.0f;
      double sm = 0, sx = 0, sx2 = 0, sy = 0, sy2 = 0;
      for (int cy = cells_.y.first[wy]; cy < cells_.y.last[wy]; ++cy)
        for (int cx = cells_.x.first[wx]; cx < cells_.x.last[wx]; ++cx) {
          const CellStats& c = cell_stats_[cy * cells_.cols() + cx];
          mn = std::min(mn, c.min_mag);
          mx = std::max(mx, c.max_mag);
          sm += c.sum_mag;
          sx += c.sum_fx;
          sx2 += c.sum_fx2;
          sy += c.sum_fy;
          sy2 += c.sum_fy2;
        }
      const double mean_x = sx / n, mean_y = sy / n;
      float* dst = out.at(wy * grid_.nx + wx);
      dst[0] = mn;
      dst[1] = mx;
      dst[2] = static_cast<float>(sm / n);
      dst[3] = static_cast<float>(std::sqrt(std::max(0.0, sx2 / n - mean_x * mean_x)));
      dst[4] = static_cast<float>(std::sqrt(std::max(0.0, sy2 / n - mean_y * mean_y)));
    }
}

}  // namespace forestpilot
