#include "forestpilot/sim/obstacle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "forestpilot/core/error.hpp"

namespace forestpilot::sim {

namespace {

constexpr std::array<std::string_view, kObstacleKindCount> kNames = {
    "tree", "branch", "foliage", "pole", "sign", "bush", "rock"};

constexpr double kInf = std::numeric_limits<double>::infinity();

// Distance from (px, py) to the segment (ax, ay)-(bx, by), and the segment parameter of the
// nearest point.
double segment_distance(double px, double py, double ax, double ay, double bx, double by,
                        double* s_out = nullptr) {
  const double dx = bx - ax, dy = by - ay;
  const double len2 = dx * dx + dy * dy;
  double s = len2 > 0.0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  if (s_out) *s_out = s;
  return std::hypot(px - (ax + s * dx), py - (ay + s * dy));
}

}  // namespace

std::string_view to_string(ObstacleKind kind) {
  return kNames[static_cast<std::size_t>(kind)];
}

ObstacleKind parse_obstacle_kind(std::string_view name, std::string_view field) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<ObstacleKind>(i);
  }
  throw Error(std::string(field) + ": unknown obstacle kind '" + std::string(name) +
              "'; use one of tree, branch, foliage, pole, sign, bush, rock");
}

Rect Obstacle::footprint() const {
  switch (kind) {
    case ObstacleKind::branch:
      return {std::min(x0_m, x1_m) - radius_m, std::max(x0_m, x1_m) + radius_m,
              std::min(y0_m, y1_m) - radius_m, std::max(y0_m, y1_m) + radius_m};
    case ObstacleKind::sign: {
      const double r = std::max(radius_m, kSignPostRadius_m);
      return {std::min({x0_m, x1_m, x_m}) - r, std::max({x0_m, x1_m, x_m}) + r,
              std::min({y0_m, y1_m, y_m}) - r, std::max({y0_m, y1_m, y_m}) + r};
    }
    default:
      return {x_m - radius_m, x_m + radius_m, y_m - radius_m, y_m + radius_m};
  }
}

Rect Obstacle::visual_footprint() const {
  Rect r = footprint();
  if (kind == ObstacleKind::tree && crown_radius_m > 0.0) {
    r.xmin = std::min(r.xmin, x_m - crown_radius_m);
    r.xmax = std::max(r.xmax, x_m + crown_radius_m);
    r.ymin = std::min(r.ymin, y_m - crown_radius_m);
    r.ymax = std::max(r.ymax, y_m + crown_radius_m);
  }
  return r;
}

double clearance(const Obstacle& o, double x, double y, double altitude_m) {
  const double z = altitude_m;
  switch (o.kind) {
    case ObstacleKind::tree:
    case ObstacleKind::pole:
      if (z < o.z_min_m || z > o.z_max_m) return kInf;
      return std::hypot(x - o.x_m, y - o.y_m) - o.radius_m;
    case ObstacleKind::sign:
      if (z >= o.z_min_m && z <= o.z_max_m) {
        return segment_distance(x, y, o.x0_m, o.y0_m, o.x1_m, o.y1_m) - o.radius_m;
      }
      if (z >= 0.0 && z < o.z_min_m) return std::hypot(x - o.x_m, y - o.y_m) - kSignPostRadius_m;
      return kInf;
    case ObstacleKind::foliage:
    case ObstacleKind::bush:
    case ObstacleKind::rock: {
      const double zc = 0.5 * (o.z_min_m + o.z_max_m);
      const double rv = 0.5 * (o.z_max_m - o.z_min_m);
      if (rv <= 0.0) return kInf;
      const double q = (z - zc) / rv;
      if (q * q >= 1.0) return kInf;
      return std::hypot(x - o.x_m, y - o.y_m) - o.radius_m * std::sqrt(1.0 - q * q);
    }
    case ObstacleKind::branch: {
      // the part of the axis whose height is within radius_m of the altitude
      const double r = o.radius_m;
      const double dz = o.z1_m - o.z0_m;
      double s_lo = 0.0, s_hi = 1.0;
      if (std::abs(dz) < 1e-9) {
        if (std::abs(z - o.z0_m) >= r) return kInf;
      } else {
        double a = (z - r - o.z0_m) / dz, b = (z + r - o.z0_m) / dz;
        if (a > b) std::swap(a, b);
        s_lo = std::max(0.0, a);
        s_hi = std::min(1.0, b);
        if (s_lo > s_hi) return kInf;
      }
      const double ax = o.x0_m + s_lo * (o.x1_m - o.x0_m), ay = o.y0_m + s_lo * (o.y1_m - o.y0_m);
      const double bx = o.x0_m + s_hi * (o.x1_m - o.x0_m), by = o.y0_m + s_hi * (o.y1_m - o.y0_m);
      double s = 0.0;
      const double d = segment_distance(x, y, ax, ay, bx, by, &s);
      const double zs = o.z0_m + (s_lo + s * (s_hi - s_lo)) * dz;
      const double h = std::abs(z - zs);
      const double half = h < r ? std::sqrt(r * r - h * h) : 0.0;
      return d - half;
    }
  }
  return kInf;
}

double footprint_clearance(const Obstacle& o, double x, double y) {
  switch (o.kind) {
    case ObstacleKind::branch:
      return segment_distance(x, y, o.x0_m, o.y0_m, o.x1_m, o.y1_m) - o.radius_m;
    case ObstacleKind::sign:
      return std::min(segment_distance(x, y, o.x0_m, o.y0_m, o.x1_m, o.y1_m) - o.radius_m,
                      std::hypot(x - o.x_m, y - o.y_m) - kSignPostRadius_m);
    default:
      return std::hypot(x - o.x_m, y - o.y_m) - o.radius_m;
  }
}

}  // namespace forestpilot::sim
