#include "forestpilot/pilots/baselines.hpp"

#include "forestpilot/core/error.hpp"

namespace forestpilot {

FlowBalancePilot::FlowBalancePilot(const FeatureLayout& layout, double gain)
    : layout_(layout), flow_group_(layout.find_group(kFlow)), gain_(gain) {
  if (flow_group_ < 0)
    throw Error("flow-balance pilot: the feature layout (" + layout.describe() +
                ") has no flow group; keep optical flow on");
}

double FlowBalancePilot::decide(const PilotInput& input) {
  // mean flow magnitude (offset 2 of the group) per half of the image, below the top third
  const int nx = layout_.grid_x(), ny = layout_.grid_y();
  double left = 0.0, right = 0.0;
  for (int wy = ny / 3; wy < ny; ++wy)
    for (int wx = 0; wx < nx; ++wx) {
      const double mean = input.features[layout_.offset(flow_group_, wy * nx + wx) + 2];
      if (2 * wx + 1 < nx)
        left += mean;
      else if (2 * wx + 1 > nx)
        right += mean;
    }
  // more flow on the left means something near on the left: go right (negative)
  return gain_ * (right - left) / (right + left + 1e-6);
}

}  // namespace forestpilot
