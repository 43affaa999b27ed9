// Top-down maps of a world and flights (for `forestpilot sim render` and evaluation reports).
#pragma once

#include <opencv2/core/mat.hpp>
#include <vector>

#include "forestpilot/sim/sim_vehicle.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot::sim {

struct MapPoint {
  double x_m = 0.0, y_m = 0.0;
  bool jump = false;  // true for the first point after a respawn (the line is broken there)
};

struct MapOptions {
  Rect area{-5.0, 45.0, -12.0, 12.0};  // world rectangle to draw (m)
  double px_per_m = 20.0;
  int scenario = -1;  // arena scenario drawn, -1 = none
};

// Draws the obstacles of `world` in `options.area` (x to the right, y up), the trajectory in
// red, collisions as black crosses, and the arena goal in blue. Returns an 8-bit BGR image.
// Legend: large trees dark brown discs, thin trees orange, crowns faint green, foliage green,
// branches brown lines, bushes light green, rocks grey, poles black, signs blue.
cv::Mat draw_map(const World& world, const std::vector<MapPoint>& path,
                 const std::vector<CollisionEvent>& collisions, const MapOptions& options);

}  // namespace forestpilot::sim
