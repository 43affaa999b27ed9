// An obstacle's cross-section at the flight altitude, as a 2-D capsule, for fast planning.
//
// The planner of the simulated expert evaluates thousands of (point, obstacle) clearances per
// decision. sim::clearance() is exact but general; at a fixed altitude every obstacle kind
// reduces to a capsule (a segment (ax, ay)-(bx, by) widened by radius_m; a circle when both ends
// coincide):
//   tree, pole            circle of the trunk radius, when the altitude is within [z_min, z_max];
//   foliage, bush, rock   circle of the ellipsoid's horizontal cut, r * sqrt(1 - q^2);
//   sign                  the board segment (radius = half thickness) within [z_min, z_max], the
//                         post circle below the board;
//   branch                the part of the axis within radius_m of the altitude, widened by
//                         radius_m (conservative: sim::clearance widens by the chord at the
//                         nearest point, which is <= radius_m, by at most radius_m, i.e. 5 cm).
// So capsule_clearance() equals sim::clearance() for every kind but branches, where it is at most
// radius_m smaller (never larger: never optimistic).
#pragma once

#include <cstdint>

#include "forestpilot/sim/obstacle.hpp"

namespace forestpilot::experts {

struct Capsule {
  double ax_m = 0.0, ay_m = 0.0;  // segment start (m)
  double bx_m = 0.0, by_m = 0.0;  // segment end (m); equal to the start for a circle
  double radius_m = 0.0;          // (m)
  std::int32_t id = 0;            // the obstacle's id
};

// The cross-section of `o` at altitude_m; false when the obstacle has none there (it cannot be
// hit at that altitude).
bool cross_section(const sim::Obstacle& o, double altitude_m, Capsule* out);

// Horizontal distance (m) from (x, y) to the capsule's boundary; negative inside.
double capsule_clearance(const Capsule& c, double x, double y);

// True when some part of the capsule lies within the horizontal field of view of a camera at
// (x, y) looking along yaw_rad (full angle hfov_deg) and within range_m of it. Exact for circles
// (the angular half-width asin(r / d) is added); segments are tested at points at most 5 cm
// apart. Occlusion is ignored.
bool in_view(const Capsule& c, double x_m, double y_m, double yaw_rad, double hfov_deg,
             double range_m);

}  // namespace forestpilot::experts
