// Memory of recent frames (beyond the paper, docs/beyond.md): the groups memory_<tau>s of the
// layout (vision/layout.hpp).
//
// The paper's features see the current frame only; a tree avoided and then out of view is
// forgotten. The memory keeps, per time constant tau, an exponential average of the column
// profile of the visual features: for each of the nx window columns and each of the window's
// values, the mean over the column's ny windows (nx * stride values, 870 for the paper's grid,
// against 6090 for the whole visual vector, so that ridge's d x d system stays small). Each step
// of length dt does m += (1 - exp(-dt / tau)) (p - m) with the current profile p; the first frame
// of a segment starts every average at its own profile.
#pragma once

#include <span>
#include <vector>

#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

class VisualMemory {
 public:
  // Finds the memory groups of `layout` (none: update() does nothing).
  explicit VisualMemory(const FeatureLayout& layout);

  bool empty() const { return groups_.empty(); }
  // Start of a segment: the next frame starts the averages.
  void reset() { started_ = false; }
  // Reads the visual part of `features` (the current frame, dt_s after the previous one), updates
  // the averages and writes them into their groups of `features` (size layout.dim()).
  void update(std::span<float> features, double dt_s);

 private:
  struct Group {
    double tau_s = 0.0;
    int offset = 0;
    std::vector<double> average;
  };
  int nx_ = 0, ny_ = 0, stride_ = 0;
  std::vector<Group> groups_;
  std::vector<double> profile_;
  bool started_ = false;
};

}  // namespace forestpilot
