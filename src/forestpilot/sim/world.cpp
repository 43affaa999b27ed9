#include "forestpilot/sim/world.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"

namespace forestpilot::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::int32_t kProceduralIdBase = 1 << 20;
constexpr std::int32_t kScenarioIdBase = 1 << 19;
constexpr int kMaxPerTile = 511;

bool fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}

bool is_attached(ObstacleKind k) {
  return k == ObstacleKind::branch || k == ObstacleKind::foliage;
}

// ---- explicit obstacle constructors (also used by the presets) ----

Obstacle make_tree(double x, double y, double r, double h, double crown_r, double crown_base) {
  Obstacle o;
  o.kind = ObstacleKind::tree;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_min_m = 0.0;
  o.z_max_m = h;
  o.crown_radius_m = crown_r;
  o.crown_base_m = crown_base;
  o.crown_top_m = crown_r > 0.0 ? std::max(h, crown_base + 0.5) + 0.5 * crown_r : 0.0;
  return o;
}

Obstacle make_branch(double x0, double y0, double z0, double x1, double y1, double z1, double r) {
  Obstacle o;
  o.kind = ObstacleKind::branch;
  o.x0_m = x0;
  o.y0_m = y0;
  o.z0_m = z0;
  o.x1_m = x1;
  o.y1_m = y1;
  o.z1_m = z1;
  o.x_m = 0.5 * (x0 + x1);
  o.y_m = 0.5 * (y0 + y1);
  o.radius_m = r;
  o.z_min_m = std::min(z0, z1) - r;
  o.z_max_m = std::max(z0, z1) + r;
  return o;
}

Obstacle make_blob(ObstacleKind kind, double x, double y, double zc, double r, double half_h) {
  Obstacle o;
  o.kind = kind;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_min_m = zc - half_h;
  o.z_max_m = zc + half_h;
  return o;
}

Obstacle make_pole(double x, double y, double r, double h) {
  Obstacle o = make_tree(x, y, r, h, 0.0, 0.0);
  o.kind = ObstacleKind::pole;
  return o;
}

Obstacle make_sign(double x, double y, double width, double top, double board_h, double yaw) {
  Obstacle o;
  o.kind = ObstacleKind::sign;
  o.x_m = x;
  o.y_m = y;
  const double c = std::cos(yaw) * 0.5 * width, s = std::sin(yaw) * 0.5 * width;
  o.x0_m = x - c;
  o.y0_m = y - s;
  o.x1_m = x + c;
  o.y1_m = y + s;
  o.radius_m = 0.02;
  o.z_min_m = top - board_h;
  o.z_max_m = top;
  return o;
}

// ---- validation ----

bool obstacle_valid(const Obstacle& o, std::string* error) {
  if (!(o.radius_m > 0.0)) return fail(error, "radius_m must be > 0");
  if (!(o.z_max_m > o.z_min_m)) return fail(error, "height must be > 0");
  if (!std::isfinite(o.x_m) || !std::isfinite(o.y_m)) return fail(error, "position must be finite");
  return true;
}

// ---- YAML helpers that name the offending field ----

struct Ctx {
  std::string source;
  [[noreturn]] void error(const std::string& field, const std::string& what) const {
    throw Error(source + ": " + field + ": " + what);
  }
};

void check_keys(const Ctx& c, const YAML::Node& n, const std::string& path,
                std::initializer_list<const char*> allowed) {
  if (!n.IsMap()) c.error(path.empty() ? "(top level)" : path, "expected a mapping");
  for (const auto& kv : n) {
    const auto key = kv.first.as<std::string>();
    bool ok = false;
    for (const char* a : allowed) ok = ok || key == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      c.error(path.empty() ? key : path + "." + key, "unknown field; expected one of " + list);
    }
  }
}

double get_double(const Ctx& c, const YAML::Node& n, const std::string& path, const char* key,
                  double def) {
  const YAML::Node v = n[key];
  if (!v) return def;
  try {
    return v.as<double>();
  } catch (const YAML::Exception&) {
    c.error(path + key, "expected a number, got '" + v.as<std::string>("?") + "'");
  }
}

double get_nonneg(const Ctx& c, const YAML::Node& n, const std::string& path, const char* key,
                  double def) {
  const double v = get_double(c, n, path, key, def);
  if (!(v >= 0.0)) c.error(path + key, "must be >= 0, got " + std::to_string(v));
  return v;
}

double get_positive(const Ctx& c, const YAML::Node& n, const std::string& path, const char* key,
                    double def) {
  const double v = get_double(c, n, path, key, def);
  if (!(v > 0.0)) c.error(path + key, "must be > 0, got " + std::to_string(v));
  return v;
}

void get_range(const Ctx& c, const YAML::Node& n, const std::string& path, const char* key,
               double& lo, double& hi, bool positive) {
  const YAML::Node v = n[key];
  if (!v) return;
  try {
    if (v.IsSequence() && v.size() == 2) {
      lo = v[0].as<double>();
      hi = v[1].as<double>();
    } else {
      lo = hi = v.as<double>();
    }
  } catch (const YAML::Exception&) {
    c.error(path + key, "expected a number or a [min, max] pair");
  }
  if (positive ? !(lo > 0.0) : !(lo >= 0.0))
    c.error(path + key, std::string("must be ") + (positive ? "> 0" : ">= 0"));
  if (!(hi >= lo)) c.error(path + key, "max must be >= min");
}

std::vector<double> get_vec(const Ctx& c, const YAML::Node& n, const std::string& path,
                            const char* key, std::size_t size) {
  const YAML::Node v = n[key];
  if (!v) c.error(path + key, "missing");
  std::vector<double> out;
  try {
    if (!v.IsSequence() || v.size() != size) throw YAML::Exception(YAML::Mark(), "size");
    for (const auto& e : v) out.push_back(e.as<double>());
  } catch (const YAML::Exception&) {
    c.error(path + key, "expected a list of " + std::to_string(size) + " numbers");
  }
  return out;
}

Obstacle parse_obstacle(const Ctx& c, const YAML::Node& n, const std::string& path) {
  if (!n.IsMap()) c.error(path, "expected a mapping");
  if (!n["kind"]) c.error(path + ".kind", "missing");
  const ObstacleKind kind =
      parse_obstacle_kind(n["kind"].as<std::string>(""), c.source + ": " + path + ".kind");
  const std::string p = path + ".";
  switch (kind) {
    case ObstacleKind::tree: {
      check_keys(c, n, path,
                 {"kind", "x_m", "y_m", "radius_m", "height_m", "crown_radius_m", "crown_base_m"});
      const double h = get_positive(c, n, p, "height_m", 12.0);
      const double cr = get_nonneg(c, n, p, "crown_radius_m", 0.0);
      return make_tree(get_double(c, n, p, "x_m", 0.0), get_double(c, n, p, "y_m", 0.0),
                       get_positive(c, n, p, "radius_m", 0.2), h, cr,
                       get_nonneg(c, n, p, "crown_base_m", 0.6 * h));
    }
    case ObstacleKind::pole:
      check_keys(c, n, path, {"kind", "x_m", "y_m", "radius_m", "height_m"});
      return make_pole(get_double(c, n, p, "x_m", 0.0), get_double(c, n, p, "y_m", 0.0),
                       get_positive(c, n, p, "radius_m", 0.08),
                       get_positive(c, n, p, "height_m", 4.0));
    case ObstacleKind::branch: {
      check_keys(c, n, path, {"kind", "from", "to", "radius_m"});
      const auto a = get_vec(c, n, p, "from", 3), b = get_vec(c, n, p, "to", 3);
      return make_branch(a[0], a[1], a[2], b[0], b[1], b[2],
                         get_positive(c, n, p, "radius_m", 0.04));
    }
    case ObstacleKind::sign:
      check_keys(c, n, path,
                 {"kind", "x_m", "y_m", "width_m", "top_m", "board_height_m", "yaw_deg"});
      return make_sign(get_double(c, n, p, "x_m", 0.0), get_double(c, n, p, "y_m", 0.0),
                       get_positive(c, n, p, "width_m", 0.8), get_positive(c, n, p, "top_m", 2.0),
                       get_positive(c, n, p, "board_height_m", 0.6),
                       get_double(c, n, p, "yaw_deg", 90.0) * kPi / 180.0);
    default: {
      check_keys(c, n, path, {"kind", "x_m", "y_m", "z_m", "radius_m", "half_height_m"});
      const double hh = get_positive(c, n, p, "half_height_m", 0.5);
      return make_blob(kind, get_double(c, n, p, "x_m", 0.0), get_double(c, n, p, "y_m", 0.0),
                       get_double(c, n, p, "z_m", hh), get_positive(c, n, p, "radius_m", 0.5), hh);
    }
  }
}

std::vector<Obstacle> parse_obstacles(const Ctx& c, const YAML::Node& n, const std::string& path) {
  std::vector<Obstacle> out;
  if (!n) return out;
  if (!n.IsSequence()) c.error(path, "expected a list of obstacles");
  for (std::size_t i = 0; i < n.size(); ++i) {
    out.push_back(parse_obstacle(c, n[i], path + "[" + std::to_string(i) + "]"));
  }
  return out;
}

// ---- presets ----

Population pop(ObstacleKind k, double density, double r0, double r1, double h0, double h1,
               double l0 = 1.0, double l1 = 2.0) {
  Population p;
  p.kind = k;
  p.density_per_m2 = density;
  p.radius_min_m = r0;
  p.radius_max_m = r1;
  p.height_min_m = h0;
  p.height_max_m = h1;
  p.length_min_m = l0;
  p.length_max_m = l1;
  return p;
}

// The park mix for a total tree density (mostly large trees, a few thin ones, some low branches,
// bushes and park furniture).
std::vector<Population> park_mix(double trees_per_m2) {
  const double d = trees_per_m2;
  return {pop(ObstacleKind::tree, 0.85 * d, 0.12, 0.45, 10.0, 20.0),
          pop(ObstacleKind::tree, 0.15 * d, 0.04, 0.095, 4.0, 8.0),
          pop(ObstacleKind::branch, 0.30 * d, 0.025, 0.06, 0.8, 2.4, 1.0, 3.0),
          pop(ObstacleKind::foliage, 0.25 * d, 0.5, 1.1, 1.0, 2.6, 0.4, 0.8),
          pop(ObstacleKind::bush, 0.30 * d, 0.4, 1.0, 0.6, 1.6),
          pop(ObstacleKind::rock, 0.10 * d, 0.2, 0.7, 0.2, 0.7),
          pop(ObstacleKind::pole, 0.04 * d, 0.05, 0.10, 3.0, 6.0),
          pop(ObstacleKind::sign, 0.02 * d, 0.02, 0.02, 1.8, 2.4, 0.6, 1.2)};
}

std::vector<Population> dense_mix(double trees_per_m2) {
  const double d = trees_per_m2;
  return {pop(ObstacleKind::tree, 0.55 * d, 0.10, 0.40, 10.0, 22.0),
          pop(ObstacleKind::tree, 0.45 * d, 0.025, 0.095, 3.0, 9.0),
          pop(ObstacleKind::branch, 0.40 * d, 0.015, 0.05, 0.5, 2.8, 0.8, 2.5),
          pop(ObstacleKind::foliage, 0.25 * d, 0.35, 0.9, 0.6, 2.6, 0.3, 0.7),
          pop(ObstacleKind::bush, 0.10 * d, 0.3, 0.8, 0.5, 1.4),
          pop(ObstacleKind::rock, 0.03 * d, 0.2, 0.6, 0.2, 0.6)};
}

std::vector<Scenario> arena_scenarios() {
  // fake trees: 0.12 m trunks with artificial foliage above head height
  auto fake = [](double x, double y) { return make_tree(x, y, 0.12, 3.0, 0.7, 2.1); };
  struct Layout {
    const char* name;
    std::vector<std::pair<double, double>> trees;
  };
  const std::vector<Layout> layouts = {{"empty", {}},
                                       {"one-centre", {{3.0, 0.0}}},
                                       {"one-left", {{3.0, 0.35}}},
                                       {"one-right", {{3.2, -0.35}}},
                                       {"two-staggered-left-first", {{2.5, 0.3}, {4.3, -0.3}}},
                                       {"two-staggered-right-first", {{2.5, -0.3}, {4.3, 0.3}}},
                                       {"two-gate", {{3.0, 0.8}, {3.0, -0.8}}},
                                       {"two-in-line", {{2.5, 0.0}, {4.3, 0.1}}},
                                       {"two-left-wall", {{2.6, 0.5}, {3.6, 0.1}}},
                                       {"two-right-wall", {{2.6, -0.5}, {3.6, -0.1}}},
                                       {"two-near-far", {{2.0, -0.15}, {4.8, 0.4}}}};
  std::vector<Scenario> out;
  for (std::size_t s = 0; s < layouts.size(); ++s) {
    Scenario sc;
    sc.name = layouts[s].name;
    sc.start_x_m = 0.0;
    sc.start_y_m = 0.0;
    sc.goal_x_m = 6.5;
    sc.goal_y_m = 0.0;
    for (const auto& [x, y] : layouts[s].trees) sc.obstacles.push_back(fake(x, y));
    out.push_back(std::move(sc));
  }
  return out;
}

WorldParams preset_params(const std::string& name, std::uint64_t seed) {
  WorldParams p;
  p.name = name;
  if (name == "arena") {
    p.vehicle.forward_speed_mps = 0.35;
    p.vehicle.max_lateral_speed_mps = 0.5;
    p.vehicle.altitude_m = 1.2;
    p.arena = true;
    p.appearance = make_appearance("arena", seed);
  } else if (name == "park" || name == "park-test") {
    p.vehicle.forward_speed_mps = 1.0;
    p.vehicle.max_lateral_speed_mps = 1.0;
    p.populations = park_mix(name == "park" ? 1.0 / 144.0 : 1.0 / 100.0);
    p.appearance = make_appearance("park", seed);
  } else if (name == "dense") {
    p.vehicle.forward_speed_mps = 1.5;
    p.vehicle.max_lateral_speed_mps = 1.5;
    p.vehicle.max_lateral_accel_mps2 = 3.0;
    p.camera.width = 640;
    p.camera.height = 360;
    p.camera.rate_hz = 30.0;
    p.populations = dense_mix(1.0 / 9.0);
    p.appearance = make_appearance("forest", seed);
  } else {
    throw Error("unknown world preset '" + name +
                "'; use one of arena, park, park-test, dense, or a .yaml world file");
  }
  return p;
}

float jitter(Rng& rng, float v, double rel) {
  return static_cast<float>(std::clamp(v * (1.0 + rng.uniform(-rel, rel)), 0.0, 255.0));
}

void set3(float* dst, Rng& rng, float b, float g, float r, double rel) {
  dst[0] = jitter(rng, b, rel);
  dst[1] = jitter(rng, g, rel);
  dst[2] = jitter(rng, r, rel);
}

std::uint64_t tile_seed(std::uint64_t seed, std::int64_t tx, std::int64_t ty, std::size_t pop) {
  return derive_seed(derive_seed(seed, "world/tile", static_cast<std::uint64_t>(tx),
                                 static_cast<std::uint64_t>(ty)),
                     "population", pop);
}

}  // namespace

// ---- params ----

double CameraParams::focal_px() const {
  return 0.5 * width / std::tan(0.5 * hfov_deg * kPi / 180.0);
}

Validity CameraParams::is_valid() const {
  if (width < 8 || width > 8192) return Invalid{"width", "must be in [8, 8192]"};
  if (height < 8 || height > 8192) return Invalid{"height", "must be in [8, 8192]"};
  if (views < 1 || views > 4) return Invalid{"views", "must be in [1, 4]"};
  if (views == 1 && !(hfov_deg > 1.0 && hfov_deg < 170.0))
    return Invalid{"hfov_deg", "must be in (1, 170)"};
  if (views > 1 && !(hfov_deg > 1.0 && hfov_deg <= 180.0))
    return Invalid{"hfov_deg", "must be in (1, 180] for a camera of several views"};
  if (!(rate_hz > 0.0 && rate_hz <= 1000.0)) return Invalid{"rate_hz", "must be in (0, 1000]"};
  if (!(noise_stddev >= 0.0)) return Invalid{"noise_stddev", "must be >= 0"};
  if (jpeg_quality < 0 || jpeg_quality > 100) return Invalid{"jpeg_quality", "must be in [0, 100]"};
  if (!(max_range_m >= 0.0)) return Invalid{"max_range_m", "must be >= 0"};
  return {};
}

Validity Population::is_valid() const {
  if (!(density_per_m2 >= 0.0)) return Invalid{"density_per_m2", "must be >= 0"};
  if (!(radius_min_m > 0.0 && radius_max_m >= radius_min_m))
    return Invalid{"radius_m", "must be > 0 with max >= min"};
  if (!(height_min_m > 0.0 && height_max_m >= height_min_m))
    return Invalid{"height_m", "must be > 0 with max >= min"};
  if (!(length_min_m > 0.0 && length_max_m >= length_min_m))
    return Invalid{"length_m", "must be > 0 with max >= min"};
  return {};
}

Validity WorldParams::is_valid() const {
  if (const Validity v = vehicle.is_valid(); !v) return v.within("vehicle");
  if (const Validity v = camera.is_valid(); !v) return v.within("camera");
  if (!(control_rate_hz > 0.0 && control_rate_hz <= camera.rate_hz * 10.0))
    return Invalid{"control.rate_hz", "must be > 0"};
  if (!(tile_size_m >= 5.0 && tile_size_m <= 1000.0))
    return Invalid{"forest.tile_size_m", "must be in [5, 1000]"};
  double per_tile = 0.0;
  for (std::size_t i = 0; i < populations.size(); ++i) {
    if (const Validity v = populations[i].is_valid(); !v)
      return v.within("forest.populations[" + std::to_string(i) + "]");
    per_tile += populations[i].density_per_m2 * tile_size_m * tile_size_m;
  }
  if (per_tile > 300.0)
    return Invalid{"forest.tile_size_m", "must be smaller: " + std::to_string(per_tile) +
                                             " obstacles per tile expected, at most 300"};
  if (!(clear_radius_m >= 0.0)) return Invalid{"forest.clear_radius_m", "must be >= 0"};
  if (!(appearance.haze_distance_m > 0.0))
    return Invalid{"appearance.haze_distance_m", "must be > 0"};
  if (!(appearance.canopy_coverage >= 0.0 && appearance.canopy_coverage <= 1.0))
    return Invalid{"appearance.canopy_coverage", "must be in [0, 1]"};
  return {};
}

Appearance make_appearance(const std::string& style, std::uint64_t seed) {
  Rng rng(seed, "world/appearance");
  Appearance a;
  a.sun_azimuth_rad = rng.uniform(-kPi, kPi);
  a.sun_elevation_rad = rng.uniform(0.35, 1.1);
  a.ambient = rng.uniform(0.35, 0.55);
  a.cloud_cover = rng.uniform(0.1, 0.8);
  set3(a.sky_zenith, rng, 205, 150, 95, 0.12);
  set3(a.sky_horizon, rng, 240, 225, 210, 0.06);
  if (style == "arena") {
    a.indoor = true;
    a.backdrop_radius_m = 7.0;
    a.backdrop_x_m = 3.0;
    a.backdrop_height_m = 4.0;
    a.canopy_coverage = 1.0;  // the ceiling
    a.canopy_height_m = 4.0;
    a.haze_distance_m = rng.uniform(60.0, 90.0);
    a.ambient = rng.uniform(0.5, 0.65);
    set3(a.ground_a, rng, 70, 95, 85, 0.12);  // mats
    set3(a.ground_b, rng, 60, 110, 95, 0.12);
    set3(a.bark, rng, 45, 65, 85, 0.15);
    set3(a.leaves, rng, 45, 120, 70, 0.15);
    set3(a.canopy, rng, 60, 62, 65, 0.1);  // ceiling
    set3(a.haze, rng, 150, 150, 150, 0.1);
  } else if (style == "park") {
    a.haze_distance_m = rng.uniform(60.0, 100.0);
    a.canopy_coverage = 0.0;
    set3(a.ground_a, rng, 50, 105, 100, 0.15);  // dry grass
    set3(a.ground_b, rng, 45, 130, 75, 0.15);   // grass
    set3(a.bark, rng, 60, 72, 85, 0.2);
    set3(a.leaves, rng, 40, 110, 60, 0.2);
    set3(a.canopy, rng, 35, 80, 45, 0.15);
    set3(a.haze, rng, 225, 215, 205, 0.05);
  } else {
    a.haze_distance_m = rng.uniform(28.0, 45.0);
    a.canopy_coverage = rng.uniform(0.55, 0.85);
    a.canopy_height_m = rng.uniform(12.0, 18.0);
    set3(a.ground_a, rng, 35, 60, 80, 0.2);  // leaf litter
    set3(a.ground_b, rng, 40, 85, 65, 0.2);  // moss
    set3(a.bark, rng, 55, 65, 75, 0.2);
    set3(a.leaves, rng, 35, 90, 50, 0.2);
    set3(a.canopy, rng, 30, 70, 40, 0.15);
    set3(a.haze, rng, 150, 170, 160, 0.08);
  }
  return a;
}

// ---- world ----

std::vector<std::string> World::preset_names() {
  return {"arena", "park", "park-test", "dense"};
}

World World::from_preset(const std::string& name, std::uint64_t seed) {
  WorldParams p = preset_params(name, seed);
  std::vector<Scenario> scenarios;
  if (name == "arena") scenarios = arena_scenarios();
  return World(std::move(p), {}, std::move(scenarios), seed);
}

World World::load(const std::string& preset_or_file, std::uint64_t seed) {
  const auto ends = [&](const char* suf) {
    const std::string s(suf);
    return preset_or_file.size() >= s.size() &&
           preset_or_file.compare(preset_or_file.size() - s.size(), s.size(), s) == 0;
  };
  if (ends(".yaml") || ends(".yml")) return from_yaml_file(preset_or_file, seed);
  return from_preset(preset_or_file, seed);
}

World World::from_yaml_file(const std::string& path, std::uint64_t seed) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the world file; check the path");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_yaml_string(ss.str(), seed, path);
}

namespace {

// ---- the sections of a world file (World::from_yaml_string reads them in this order) ----

// flight: the forward speed and the altitude.
void parse_flight(const Ctx& c, const YAML::Node& n, VehicleParams& v) {
  check_keys(c, n, "flight", {"speed_mps", "altitude_m"});
  v.forward_speed_mps = get_nonneg(c, n, "flight.", "speed_mps", v.forward_speed_mps);
  v.altitude_m = get_positive(c, n, "flight.", "altitude_m", v.altitude_m);
}

// camera: size, field of view, rate, noise, compression, draw distance, views.
void parse_camera(const Ctx& c, const YAML::Node& n, CameraParams& cam) {
  check_keys(c, n, "camera",
             {"width", "height", "hfov_deg", "rate_hz", "noise_stddev", "jpeg_quality",
              "max_range_m", "views"});
  cam.width = static_cast<int>(get_positive(c, n, "camera.", "width", cam.width));
  cam.height = static_cast<int>(get_positive(c, n, "camera.", "height", cam.height));
  cam.hfov_deg = get_positive(c, n, "camera.", "hfov_deg", cam.hfov_deg);
  cam.rate_hz = get_positive(c, n, "camera.", "rate_hz", cam.rate_hz);
  cam.noise_stddev = get_nonneg(c, n, "camera.", "noise_stddev", cam.noise_stddev);
  cam.jpeg_quality =
      static_cast<int>(get_nonneg(c, n, "camera.", "jpeg_quality", cam.jpeg_quality));
  cam.max_range_m = get_nonneg(c, n, "camera.", "max_range_m", cam.max_range_m);
  cam.views = static_cast<int>(get_positive(c, n, "camera.", "views", cam.views));
}

// vehicle: the lateral dynamics, the latency, the body, the yaw drift and the IMU's noise.
void parse_vehicle(const Ctx& c, const YAML::Node& n, VehicleParams& v) {
  check_keys(c, n, "vehicle",
             {"max_lateral_speed_mps", "lateral_tau_s", "max_lateral_accel_mps2", "latency_s",
              "body_radius_m", "physics_dt_s", "yaw_drift_stddev_radps", "yaw_drift_walk_radps",
              "yaw_drift_fade_s", "yaw_hold_tau_s", "imu_velocity_noise_mps",
              "imu_velocity_bias_mps", "imu_yaw_noise_rad"});
  const std::string q = "vehicle.";
  v.max_lateral_speed_mps = get_positive(c, n, q, "max_lateral_speed_mps", v.max_lateral_speed_mps);
  v.lateral_tau_s = get_positive(c, n, q, "lateral_tau_s", v.lateral_tau_s);
  v.max_lateral_accel_mps2 =
      get_positive(c, n, q, "max_lateral_accel_mps2", v.max_lateral_accel_mps2);
  v.latency_s = get_nonneg(c, n, q, "latency_s", v.latency_s);
  v.body_radius_m = get_positive(c, n, q, "body_radius_m", v.body_radius_m);
  v.physics_dt_s = get_positive(c, n, q, "physics_dt_s", v.physics_dt_s);
  v.yaw_drift_stddev_radps =
      get_nonneg(c, n, q, "yaw_drift_stddev_radps", v.yaw_drift_stddev_radps);
  v.yaw_drift_walk_radps = get_nonneg(c, n, q, "yaw_drift_walk_radps", v.yaw_drift_walk_radps);
  v.yaw_drift_fade_s = get_positive(c, n, q, "yaw_drift_fade_s", v.yaw_drift_fade_s);
  v.yaw_hold_tau_s = get_positive(c, n, q, "yaw_hold_tau_s", v.yaw_hold_tau_s);
  v.imu_velocity_noise_mps =
      get_nonneg(c, n, q, "imu_velocity_noise_mps", v.imu_velocity_noise_mps);
  v.imu_velocity_bias_mps = get_nonneg(c, n, q, "imu_velocity_bias_mps", v.imu_velocity_bias_mps);
  v.imu_yaw_noise_rad = get_nonneg(c, n, q, "imu_yaw_noise_rad", v.imu_yaw_noise_rad);
}

// One entry of forest.populations (`path` names it): a kind, its density and its size ranges.
Population parse_population(const Ctx& c, const YAML::Node& e, const std::string& path) {
  check_keys(c, e, path, {"kind", "density_per_m2", "radius_m", "height_m", "length_m"});
  if (!e["kind"]) c.error(path + ".kind", "missing");
  if (!e["density_per_m2"]) c.error(path + ".density_per_m2", "missing");
  Population pp;
  pp.kind = parse_obstacle_kind(e["kind"].as<std::string>(""), c.source + ": " + path + ".kind");
  pp.density_per_m2 = get_nonneg(c, e, path + ".", "density_per_m2", 0.0);
  get_range(c, e, path + ".", "radius_m", pp.radius_min_m, pp.radius_max_m, true);
  get_range(c, e, path + ".", "height_m", pp.height_min_m, pp.height_max_m, true);
  get_range(c, e, path + ".", "length_m", pp.length_min_m, pp.length_max_m, true);
  return pp;
}

// forest: the tiles, the clearing around the start, and the populations (replacing the base's).
void parse_forest(const Ctx& c, const YAML::Node& n, WorldParams& p) {
  check_keys(c, n, "forest", {"tile_size_m", "clear_radius_m", "populations"});
  p.tile_size_m = get_positive(c, n, "forest.", "tile_size_m", p.tile_size_m);
  p.clear_radius_m = get_nonneg(c, n, "forest.", "clear_radius_m", p.clear_radius_m);
  const auto ps = n["populations"];
  if (!ps) return;
  if (!ps.IsSequence()) c.error("forest.populations", "expected a list");
  p.populations.clear();
  for (std::size_t i = 0; i < ps.size(); ++i)
    p.populations.push_back(
        parse_population(c, ps[i], "forest.populations[" + std::to_string(i) + "]"));
}

// appearance: a style (drawn anew from the seed) and the values that override it.
void parse_appearance(const Ctx& c, const YAML::Node& n, std::uint64_t seed, Appearance& a) {
  check_keys(c, n, "appearance",
             {"style", "haze_distance_m", "canopy_coverage", "cloud_cover", "ambient"});
  if (n["style"]) {
    const auto style = n["style"].as<std::string>("");
    if (style != "forest" && style != "park" && style != "arena")
      c.error("appearance.style", "unknown style '" + style + "'; use forest, park or arena");
    a = make_appearance(style, seed);
  }
  a.haze_distance_m = get_positive(c, n, "appearance.", "haze_distance_m", a.haze_distance_m);
  a.canopy_coverage = get_nonneg(c, n, "appearance.", "canopy_coverage", a.canopy_coverage);
  a.cloud_cover = get_nonneg(c, n, "appearance.", "cloud_cover", a.cloud_cover);
  a.ambient = get_nonneg(c, n, "appearance.", "ambient", a.ambient);
}

// scenarios: each a name, a start, a goal and its own obstacles (replacing the base's).
std::vector<Scenario> parse_scenarios(const Ctx& c, const YAML::Node& n) {
  if (!n.IsSequence()) c.error("scenarios", "expected a list");
  std::vector<Scenario> scenarios;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string path = "scenarios[" + std::to_string(i) + "]";
    const YAML::Node e = n[i];
    check_keys(c, e, path, {"name", "start", "goal", "obstacles"});
    Scenario sc;
    sc.name = e["name"] ? e["name"].as<std::string>() : "scenario-" + std::to_string(i);
    const auto s = get_vec(c, e, path + ".", "start", 2);
    const auto g = get_vec(c, e, path + ".", "goal", 2);
    sc.start_x_m = s[0];
    sc.start_y_m = s[1];
    sc.goal_x_m = g[0];
    sc.goal_y_m = g[1];
    sc.obstacles = parse_obstacles(c, e["obstacles"], path + ".obstacles");
    scenarios.push_back(std::move(sc));
  }
  return scenarios;
}

}  // namespace

World World::from_yaml_string(const std::string& text, std::uint64_t seed,
                              const std::string& source) {
  const Ctx c{source};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(source + ": invalid YAML at line " + std::to_string(e.mark.line + 1) + ": " +
                e.msg);
  }
  if (!root || root.IsNull()) c.error("(top level)", "empty world file");
  check_keys(c, root, "",
             {"name", "base", "flight", "camera", "control", "vehicle", "forest", "appearance",
              "obstacles", "arena", "scenarios"});
  // the base preset, then each section over it
  const std::string base = root["base"] ? root["base"].as<std::string>() : "park";
  WorldParams p;
  try {
    p = preset_params(base, seed);
  } catch (const Error& e) {
    c.error("base", e.what());
  }
  std::vector<Scenario> scenarios;
  if (base == "arena") scenarios = arena_scenarios();
  p.name = root["name"] ? root["name"].as<std::string>() : source;
  if (const auto n = root["flight"]) parse_flight(c, n, p.vehicle);
  if (const auto n = root["camera"]) parse_camera(c, n, p.camera);
  if (const auto n = root["control"]) {
    check_keys(c, n, "control", {"rate_hz"});
    p.control_rate_hz = get_positive(c, n, "control.", "rate_hz", p.control_rate_hz);
  }
  if (const auto n = root["vehicle"]) parse_vehicle(c, n, p.vehicle);
  if (const auto n = root["forest"]) parse_forest(c, n, p);
  if (const auto n = root["appearance"]) parse_appearance(c, n, seed, p.appearance);
  if (root["arena"]) p.arena = root["arena"].as<bool>(false);
  std::vector<Obstacle> obstacles = parse_obstacles(c, root["obstacles"], "obstacles");
  if (const auto n = root["scenarios"]) scenarios = parse_scenarios(c, n);
  if (const Validity v = p.is_valid(); !v) throw Error(source + ": " + v.message());
  return World(std::move(p), std::move(obstacles), std::move(scenarios), seed);
}

World::World(WorldParams params, std::vector<Obstacle> obstacles, std::vector<Scenario> scenarios,
             std::uint64_t seed)
    : seed_(seed) {
  if (const Validity v = params.is_valid(); !v)
    throw Error("world '" + params.name + "': " + v.message());
  std::string err;
  if (obstacles.size() >= static_cast<std::size_t>(kScenarioIdBase - 1))
    throw Error("world '" + params.name + "': too many explicit obstacles");
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    if (!obstacle_valid(obstacles[i], &err))
      throw Error("world '" + params.name + "': obstacles[" + std::to_string(i) + "]: " + err);
    obstacles[i].id = static_cast<std::int32_t>(i + 1);
    obstacles[i].look = static_cast<std::uint32_t>(derive_seed(seed, "world/explicit", i));
  }
  if (scenarios.size() > 120) throw Error("world '" + params.name + "': at most 120 scenarios");
  for (std::size_t s = 0; s < scenarios.size(); ++s) {
    auto& list = scenarios[s].obstacles;
    if (list.size() > 4000) throw Error("scenario " + std::to_string(s) + ": too many obstacles");
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (!obstacle_valid(list[i], &err))
        throw Error("world '" + params.name + "': scenarios[" + std::to_string(s) + "].obstacles[" +
                    std::to_string(i) + "]: " + err);
      list[i].id = kScenarioIdBase + static_cast<std::int32_t>(s * 4096 + i + 1);
      list[i].look = static_cast<std::uint32_t>(derive_seed(seed, "world/scenario", s, i));
    }
  }
  // how far a procedural obstacle reaches outside its tile
  double host_r = 0.0;
  for (const auto& p : params.populations)
    if (p.kind == ObstacleKind::tree) host_r = std::max(host_r, p.radius_max_m);
  for (const auto& p : params.populations) {
    double reach = p.radius_max_m;
    if (p.kind == ObstacleKind::tree) reach = std::max(p.radius_max_m * 9.0, 1.2) + 0.1;
    if (p.kind == ObstacleKind::branch) reach = host_r + p.length_max_m + p.radius_max_m;
    if (p.kind == ObstacleKind::foliage) reach = host_r + 0.6 + 2.0 * p.radius_max_m;
    if (p.kind == ObstacleKind::sign) reach = 0.5 * p.length_max_m + 0.05;
    max_reach_m_ = std::max(max_reach_m_, reach);
  }
  params_ = std::make_shared<const WorldParams>(std::move(params));
  explicit_ = std::make_shared<const std::vector<Obstacle>>(std::move(obstacles));
  scenarios_ = std::make_shared<const std::vector<Scenario>>(std::move(scenarios));
}

World World::with_camera(const CameraParams& camera) const {
  if (const Validity v = camera.is_valid().within("camera"); !v)
    throw Error("world '" + params_->name + "': " + v.message());
  World copy = *this;
  auto params = std::make_shared<WorldParams>(*params_);
  params->camera = camera;
  copy.params_ = std::move(params);
  return copy;
}

World load_world(const std::string& preset_or_file, std::uint64_t seed, const WideView& view) {
  World world = World::load(preset_or_file, seed);
  if (!view.on()) return world;
  CameraParams camera = world.params().camera;
  camera.hfov_deg = view.hfov_deg;
  camera.views = view.views;
  return world.with_camera(camera);
}

const Scenario& World::scenario(int index) const {
  if (index < 0 || index >= scenario_count())
    throw Error("scenario " + std::to_string(index) + " does not exist; world '" + params_->name +
                "' has " + std::to_string(scenario_count()));
  return (*scenarios_)[static_cast<std::size_t>(index)];
}

void World::tile_obstacles(std::int64_t tx, std::int64_t ty, std::vector<Obstacle>& out) const {
  out.clear();
  const WorldParams& p = *params_;
  const double t = p.tile_size_m;
  const double x0 = static_cast<double>(tx) * t, y0 = static_cast<double>(ty) * t;
  std::size_t hosts_end = 0;
  // two passes: free-standing kinds first, then what hangs on the tile's trees
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t pi = 0; pi < p.populations.size(); ++pi) {
      const Population& pp = p.populations[pi];
      if (is_attached(pp.kind) != (pass == 1)) continue;
      Rng rng(tile_seed(seed_, tx, ty, pi));
      const int n = rng.poisson(pp.density_per_m2 * t * t);
      for (int k = 0; k < n; ++k) {
        const double r = rng.uniform(pp.radius_min_m, pp.radius_max_m);
        const double h = rng.uniform(pp.height_min_m, pp.height_max_m);
        const double len = rng.uniform(pp.length_min_m, pp.length_max_m);
        const double ux = rng.uniform(), uy = rng.uniform(), ua = rng.uniform();
        const std::uint64_t pick = rng.next();
        const auto look = static_cast<std::uint32_t>(rng.next());
        // large trees of this tile can carry branches and foliage
        const Obstacle* host = nullptr;
        if (pass == 1) {
          std::size_t hosts = 0;
          for (std::size_t i = 0; i < hosts_end; ++i)
            if (out[i].kind == ObstacleKind::tree && out[i].radius_m >= kThinTreeRadius_m) ++hosts;
          if (hosts > 0) {
            std::size_t want = pick % hosts;
            for (std::size_t i = 0; i < hosts_end; ++i) {
              if (out[i].kind == ObstacleKind::tree && out[i].radius_m >= kThinTreeRadius_m) {
                if (want == 0) {
                  host = &out[i];
                  break;
                }
                --want;
              }
            }
          }
        }
        const double ax = x0 + ux * t, ay = y0 + uy * t, az = ua * 2.0 * kPi;
        const double hx = host ? host->x_m : ax, hy = host ? host->y_m : ay;
        const double hr = host ? host->radius_m : 0.0;
        Obstacle o;
        switch (pp.kind) {
          case ObstacleKind::tree: {
            const bool thin = r < kThinTreeRadius_m;
            const double cr = thin ? 0.6 + 6.0 * r : std::min(1.5 + 6.0 * r, 9.0 * r + 0.5);
            const double base = std::max(thin ? 2.8 : 4.0, h * (thin ? 0.5 : 0.55));
            o = make_tree(ax, ay, r, h, cr, base);
            break;
          }
          case ObstacleKind::pole:
            o = make_pole(ax, ay, r, h);
            break;
          case ObstacleKind::sign:
            o = make_sign(ax, ay, len, h, 0.6, az);
            break;
          case ObstacleKind::bush:
            o = make_blob(pp.kind, ax, ay, 0.5 * h, r, 0.5 * h);
            break;
          case ObstacleKind::rock:
            o = make_blob(pp.kind, ax, ay, 0.35 * h, r, 0.65 * h);
            break;
          case ObstacleKind::branch: {
            const double slant =
                (static_cast<double>(look % 1001) / 1000.0 - 0.5) * 50.0 * kPi / 180.0;
            const double c = std::cos(az), s = std::sin(az);
            const double bx = hx + hr * c, by = hy + hr * s;
            o = make_branch(bx, by, h, bx + len * std::cos(slant) * c,
                            by + len * std::cos(slant) * s, h + len * std::sin(slant), r);
            break;
          }
          case ObstacleKind::foliage: {
            const double d = host ? hr + 0.6 * ux + 0.6 * r : 0.0;
            o = make_blob(pp.kind, hx + d * std::cos(az), hy + d * std::sin(az), h, r, len);
            if (!host) {
              o.x_m = ax;
              o.y_m = ay;
            }
            break;
          }
        }
        o.look = look;
        if (out.size() >= static_cast<std::size_t>(kMaxPerTile)) break;
        o.id =
            kProceduralIdBase + static_cast<std::int32_t>(((tx & 2047) << 19) | ((ty & 1023) << 9) |
                                                          static_cast<std::int64_t>(out.size()));
        out.push_back(o);
      }
      if (pass == 0) hosts_end = out.size();
    }
  }
  // the clear zone around the origin (where flights start)
  if (p.clear_radius_m > 0.0) {
    const double cr = p.clear_radius_m;
    std::erase_if(out, [&](const Obstacle& o) { return footprint_clearance(o, 0.0, 0.0) < cr; });
  }
}

void World::obstacles_in(const Rect& rect, std::vector<Obstacle>& out, int scenario,
                         bool visual) const {
  out.clear();
  const auto touches = [&](const Obstacle& o) {
    return (visual ? o.visual_footprint() : o.footprint()).intersects(rect);
  };
  for (const auto& o : *explicit_)
    if (touches(o)) out.push_back(o);
  if (scenario >= 0)
    for (const auto& o : this->scenario(scenario).obstacles)
      if (touches(o)) out.push_back(o);
  const WorldParams& p = *params_;
  if (p.populations.empty()) return;
  const double t = p.tile_size_m, m = max_reach_m_;
  const auto tx0 = static_cast<std::int64_t>(std::floor((rect.xmin - m) / t));
  const auto tx1 = static_cast<std::int64_t>(std::floor((rect.xmax + m) / t));
  const auto ty0 = static_cast<std::int64_t>(std::floor((rect.ymin - m) / t));
  const auto ty1 = static_cast<std::int64_t>(std::floor((rect.ymax + m) / t));
  thread_local std::vector<Obstacle> tile;
  for (std::int64_t tx = tx0; tx <= tx1; ++tx) {
    for (std::int64_t ty = ty0; ty <= ty1; ++ty) {
      tile_obstacles(tx, ty, tile);
      for (const auto& o : tile)
        if (touches(o)) out.push_back(o);
    }
  }
}

WorldStats World::measure(double half_size_m) const {
  WorldStats st;
  const double t = params_->tile_size_m;
  const auto n = static_cast<std::int64_t>(std::ceil(half_size_m / t));
  std::vector<Obstacle> tile;
  double radius_sum = 0.0, thin_sum = 0.0;
  long count[kObstacleKindCount] = {};
  long large = 0, thin = 0;
  for (std::int64_t tx = -n; tx < n; ++tx) {
    for (std::int64_t ty = -n; ty < n; ++ty) {
      tile_obstacles(tx, ty, tile);
      ++st.tiles;
      for (const auto& o : tile) {
        ++count[static_cast<int>(o.kind)];
        if (o.kind == ObstacleKind::tree) {
          radius_sum += o.radius_m;
          if (o.is_thin_tree()) {
            ++thin;
            thin_sum += o.radius_m;
          } else {
            ++large;
          }
        }
      }
    }
  }
  st.area_m2 = st.tiles * t * t;
  for (int k = 0; k < kObstacleKindCount; ++k) st.per_m2[k] = count[k] / st.area_m2;
  st.large_trees_per_m2 = large / st.area_m2;
  st.thin_trees_per_m2 = thin / st.area_m2;
  const long trees = count[static_cast<int>(ObstacleKind::tree)];
  st.mean_trunk_radius_m = trees > 0 ? radius_sum / trees : 0.0;
  st.mean_thin_radius_m = thin > 0 ? thin_sum / thin : 0.0;
  return st;
}

}  // namespace forestpilot::sim
