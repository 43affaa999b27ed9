#include "forestpilot/control/visual_memory.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace forestpilot {

VisualMemory::VisualMemory(const FeatureLayout& layout)
    : nx_(layout.grid_x()), ny_(layout.grid_y()), stride_(layout.window_stride()) {
  const auto profile_size = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(stride_);
  for (int g = 0; g < static_cast<int>(layout.groups().size()); ++g) {
    const auto tau = seconds_of_group(layout.groups()[g].name, kMemoryPrefix);
    if (!tau) continue;
    assert(layout.groups()[g].size == static_cast<int>(profile_size));
    groups_.push_back({*tau, layout.offset(g), std::vector<double>(profile_size, 0.0)});
  }
  if (!groups_.empty()) profile_.assign(profile_size, 0.0);
}

void VisualMemory::update(std::span<float> features, double dt_s) {
  if (groups_.empty()) return;
  // the column profile: window (row r, column c) is window r * nx + c
  std::fill(profile_.begin(), profile_.end(), 0.0);
  for (int r = 0; r < ny_; ++r)
    for (int c = 0; c < nx_; ++c) {
      const float* window = features.data() + (static_cast<std::size_t>(r) * nx_ + c) * stride_;
      double* column = profile_.data() + static_cast<std::size_t>(c) * stride_;
      for (int k = 0; k < stride_; ++k) column[k] += window[k];
    }
  const double inv_rows = 1.0 / ny_;
  for (double& v : profile_) v *= inv_rows;

  for (auto& g : groups_) {
    if (!started_) {
      g.average = profile_;
    } else {
      const double alpha = 1.0 - std::exp(-std::max(0.0, dt_s) / g.tau_s);
      for (std::size_t i = 0; i < profile_.size(); ++i)
        g.average[i] += alpha * (profile_[i] - g.average[i]);
    }
    for (std::size_t i = 0; i < g.average.size(); ++i)
      features[static_cast<std::size_t>(g.offset) + i] = static_cast<float>(g.average[i]);
  }
  started_ = true;
}

}  // namespace forestpilot
