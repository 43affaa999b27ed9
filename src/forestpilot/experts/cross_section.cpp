#include "forestpilot/experts/cross_section.hpp"

#include <algorithm>
#include <cmath>

namespace forestpilot::experts {

namespace {

constexpr double kPi = 3.14159265358979323846;

void set_circle(Capsule* out, double x, double y, double r, std::int32_t id) {
  *out = {x, y, x, y, r, id};
}

// True when the circle (dx, dy, r) relative to the camera, in the camera's heading frame, is in
// view: its angular interval overlaps [-half, half] and its nearest point is within range.
bool circle_in_view(double fx, double fy, double r, double half_rad, double range_m) {
  const double d = std::hypot(fx, fy);
  if (d - r > range_m) return false;
  if (d <= r) return true;  // the camera is inside
  const double angle = std::abs(std::atan2(fy, fx));
  const double width = std::asin(std::min(1.0, r / d));
  return angle - width <= half_rad;
}

}  // namespace

bool cross_section(const sim::Obstacle& o, double altitude_m, Capsule* out) {
  const double z = altitude_m;
  switch (o.kind) {
    case sim::ObstacleKind::tree:
    case sim::ObstacleKind::pole:
      if (z < o.z_min_m || z > o.z_max_m) return false;
      set_circle(out, o.x_m, o.y_m, o.radius_m, o.id);
      return true;
    case sim::ObstacleKind::sign:
      if (z >= o.z_min_m && z <= o.z_max_m) {
        *out = {o.x0_m, o.y0_m, o.x1_m, o.y1_m, o.radius_m, o.id};
        return true;
      }
      if (z >= 0.0 && z < o.z_min_m) {
        set_circle(out, o.x_m, o.y_m, sim::kSignPostRadius_m, o.id);
        return true;
      }
      return false;
    case sim::ObstacleKind::foliage:
    case sim::ObstacleKind::bush:
    case sim::ObstacleKind::rock: {
      const double zc = 0.5 * (o.z_min_m + o.z_max_m);
      const double rv = 0.5 * (o.z_max_m - o.z_min_m);
      if (rv <= 0.0) return false;
      const double q = (z - zc) / rv;
      if (q * q >= 1.0) return false;
      set_circle(out, o.x_m, o.y_m, o.radius_m * std::sqrt(1.0 - q * q), o.id);
      return true;
    }
    case sim::ObstacleKind::branch: {
      // the part of the axis whose height is within radius_m of the altitude
      const double r = o.radius_m;
      const double dz = o.z1_m - o.z0_m;
      double s_lo = 0.0, s_hi = 1.0;
      if (std::abs(dz) < 1e-9) {
        if (std::abs(z - o.z0_m) >= r) return false;
      } else {
        double a = (z - r - o.z0_m) / dz, b = (z + r - o.z0_m) / dz;
        if (a > b) std::swap(a, b);
        s_lo = std::max(0.0, a);
        s_hi = std::min(1.0, b);
        if (s_lo > s_hi) return false;
      }
      *out = {o.x0_m + s_lo * (o.x1_m - o.x0_m),
              o.y0_m + s_lo * (o.y1_m - o.y0_m),
              o.x0_m + s_hi * (o.x1_m - o.x0_m),
              o.y0_m + s_hi * (o.y1_m - o.y0_m),
              r,
              o.id};
      return true;
    }
  }
  return false;
}

double capsule_clearance(const Capsule& c, double x, double y) {
  const double dx = c.bx_m - c.ax_m, dy = c.by_m - c.ay_m;
  const double len2 = dx * dx + dy * dy;
  double s = len2 > 0.0 ? ((x - c.ax_m) * dx + (y - c.ay_m) * dy) / len2 : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  const double ex = x - (c.ax_m + s * dx), ey = y - (c.ay_m + s * dy);
  return std::sqrt(ex * ex + ey * ey) - c.radius_m;
}

bool in_view(const Capsule& c, double x_m, double y_m, double yaw_rad, double hfov_deg,
             double range_m) {
  const double half = 0.5 * hfov_deg * kPi / 180.0;
  const double cs = std::cos(yaw_rad), sn = std::sin(yaw_rad);
  const auto test = [&](double px, double py) {
    const double wx = px - x_m, wy = py - y_m;
    return circle_in_view(cs * wx + sn * wy, -sn * wx + cs * wy, c.radius_m, half, range_m);
  };
  const double len = std::hypot(c.bx_m - c.ax_m, c.by_m - c.ay_m);
  const int n = std::max(1, static_cast<int>(std::ceil(len / 0.05)));
  for (int i = 0; i <= n; ++i) {
    const double s = static_cast<double>(i) / n;
    if (test(c.ax_m + s * (c.bx_m - c.ax_m), c.ay_m + s * (c.by_m - c.ay_m))) return true;
  }
  return false;
}

}  // namespace forestpilot::experts
