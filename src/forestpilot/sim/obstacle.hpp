// Obstacles of the embedded forest and their geometry.
//
// Every obstacle stands on the ground plane z = 0 (world frame, REP 103: x forward, y left, z up,
// metres). Each kind has one shape:
//   tree, pole  vertical cylinder: centre (x_m, y_m), radius_m, from z_min_m = 0 to z_max_m. A tree
//               also has a crown (an ellipsoid above crown_base_m) that is drawn but never
//               collides.
//   branch      thin cylinder (capsule) of radius_m from (x0,y0,z0) to (x1,y1,z1), usually slanted.
//   sign        vertical board over the segment (x0,y0)-(x1,y1), z in [z_min_m, z_max_m], thickness
//               2 radius_m, carried by a post of radius kSignPostRadius_m at (x_m, y_m) below it.
//   foliage, bush, rock
//               ellipsoid centred at (x_m, y_m, (z_min_m + z_max_m) / 2), horizontal radius
//               radius_m, vertical half extent (z_max_m - z_min_m) / 2.
// A tree with trunk radius < kThinTreeRadius_m is a "thin tree" for the failure statistics.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace forestpilot::sim {

enum class ObstacleKind : std::uint8_t { tree, branch, foliage, pole, sign, bush, rock };
inline constexpr int kObstacleKindCount = 7;

// Trunk radius below which a tree is thin (m).
inline constexpr double kThinTreeRadius_m = 0.10;
// Radius of the post that carries a sign board (m).
inline constexpr double kSignPostRadius_m = 0.04;

// "tree", "branch", ...
std::string_view to_string(ObstacleKind kind);
// Parses a kind name; throws forestpilot::Error naming `field` and the valid names otherwise.
ObstacleKind parse_obstacle_kind(std::string_view name, std::string_view field = "kind");

// Axis-aligned rectangle in the ground plane (m).
struct Rect {
  double xmin = 0.0, xmax = 0.0, ymin = 0.0, ymax = 0.0;
  bool intersects(const Rect& o) const {
    return xmin <= o.xmax && o.xmin <= xmax && ymin <= o.ymax && o.ymin <= ymax;
  }
};

struct Obstacle {
  // Unique and stable for a world and seed: the same obstacle always has the same id, and no two
  // obstacles met in a flight of up to 20 km share one. Never 0 (0 = no obstacle in id buffers).
  std::int32_t id = 0;
  ObstacleKind kind = ObstacleKind::tree;
  double x_m = 0.0, y_m = 0.0;  // anchor: trunk axis, ellipsoid centre, sign post
  double radius_m = 0.1;  // trunk / branch / ellipsoid horizontal radius; board half thickness
  double z_min_m = 0.0;   // bottom of the shape (m)
  double z_max_m = 1.0;   // top of the shape (m)
  // branch axis end points; sign board segment (z ignored)
  double x0_m = 0.0, y0_m = 0.0, z0_m = 0.0, x1_m = 0.0, y1_m = 0.0, z1_m = 0.0;
  // tree crown (appearance only): ellipsoid from crown_base_m to z_max_m + crown height
  double crown_radius_m = 0.0;  // 0 = no crown
  double crown_base_m = 0.0;
  double crown_top_m = 0.0;
  std::uint32_t look = 0;  // appearance seed (bark offset, tint)

  bool is_thin_tree() const { return kind == ObstacleKind::tree && radius_m < kThinTreeRadius_m; }
  // Bounding rectangle of everything the obstacle occupies at any height, crown excluded (m).
  Rect footprint() const;
  // Bounding rectangle including the crown, for drawing (m).
  Rect visual_footprint() const;
};

// Horizontal distance (m) from the point (x, y) to the obstacle's cross-section at altitude
// altitude_m: negative inside, +infinity when the obstacle has no cross-section at that altitude.
// Tree crowns are not part of the cross-section. Exact for cylinders, boards and ellipsoids; for
// a slanted branch the cross-section is the part of the axis within radius_m of the altitude,
// widened by the circle's chord at the nearest point.
double clearance(const Obstacle& o, double x, double y, double altitude_m);

// Horizontal distance (m) from (x, y) to the footprint at any height (crown excluded); negative
// inside. Used for respawn spots ("never within 1.5 m of an obstacle").
double footprint_clearance(const Obstacle& o, double x, double y);

}  // namespace forestpilot::sim
