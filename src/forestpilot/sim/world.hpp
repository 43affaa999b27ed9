// Worlds of the embedded simulator: presets and YAML files, unbounded procedural forests.
//
// A World is immutable once built; every const method is thread-safe. It is built from a preset
// name (arena, park, park-test, dense) or a YAML file (docs/worlds.md), plus a seed. The forest is
// generated per square ground tile from (seed, tile index): obstacles_in() regenerates the tiles
// it needs, so memory stays constant over any flight and the same seed always gives the same
// forest. Explicit obstacles (from the file) and the arena's scenarios come on top.
//
//     auto world = sim::World::from_preset("dense", 3);
//     std::vector<sim::Obstacle> near;
//     world.obstacles_in({x - 5, x + 20, y - 5, y + 5}, near);  // touching the rectangle
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/sim/dynamics.hpp"
#include "forestpilot/sim/obstacle.hpp"

namespace forestpilot::sim {

struct CameraParams {
  int width = 320;            // (px)
  int height = 240;           // (px)
  double hfov_deg = 93.0;     // horizontal field of view (deg)
  double rate_hz = 15.0;      // frame rate (Hz)
  double noise_stddev = 2.5;  // sensor noise std per channel (8-bit levels)
  int jpeg_quality = 0;       // 1..100 re-encodes every frame as JPEG (stream artifacts); 0 off
  double max_range_m = 0.0;   // draw distance (m); 0 = 2 x haze distance
  // Pinhole views side by side (renderer.hpp's camera_views): 1 is the paper's camera; 2-4 make
  // a wide camera of hfov_deg in all, up to 180 deg (beyond the paper, docs/beyond.md).
  int views = 1;

  // Focal length (px) of the pinhole: f = (width / 2) / tan(hfov / 2) (of one view: views == 1).
  double focal_px() const;
  // What a policy records of this camera.
  CameraSpec spec() const { return {width, height, rate_hz, hfov_deg, views}; }
  Validity is_valid() const;
};

// One population of the procedural forest: a Poisson number of obstacles per tile.
//   tree, pole, bush, rock: uniform position; radius_m and height_m uniform in their ranges.
//   branch: attached to a random tree of the tile with trunk radius >= 0.1 m (free-standing if
//           none), at height_m, sticking out length_m, slanted up or down by up to 25 degrees.
//   foliage: a leafy blob of horizontal radius radius_m and vertical radius length_m centred at
//           height_m, hanging next to a random tree of the tile (anywhere if none).
//   sign: board of width length_m, top at height_m, 0.6 m tall, on a post.
struct Population {
  ObstacleKind kind = ObstacleKind::tree;
  double density_per_m2 = 0.0;  // mean number per square metre (>= 0)
  double radius_min_m = 0.1, radius_max_m = 0.3;
  double height_min_m = 8.0, height_max_m = 16.0;
  double length_min_m = 1.0, length_max_m = 2.0;
  Validity is_valid() const;
};

// Per-world appearance (drawn from the seed within the preset's style; see make_appearance()).
struct Appearance {
  bool indoor = false;             // arena: camouflage backdrop and ceiling instead of sky
  double backdrop_radius_m = 0.0;  // indoor: wall circle radius around backdrop centre (m)
  double backdrop_x_m = 0.0, backdrop_y_m = 0.0;
  double backdrop_height_m = 4.0;
  double sun_azimuth_rad = 0.8;  // direction the light comes from
  double sun_elevation_rad = 0.7;
  double ambient = 0.45;          // ambient light share (0..1)
  double haze_distance_m = 40.0;  // distance at which 63% of the colour is haze (m)
  double canopy_coverage = 0.0;   // share of the sky hidden by a leaf canopy (0..1)
  double canopy_height_m = 14.0;
  double cloud_cover = 0.4;              // 0..1
  float sky_zenith[3] = {200, 140, 90};  // BGR
  float sky_horizon[3] = {235, 215, 195};
  float haze[3] = {210, 205, 200};
  float ground_a[3] = {40, 75, 85};   // leaf litter / soil
  float ground_b[3] = {45, 110, 80};  // grass / moss
  float bark[3] = {60, 75, 90};
  float leaves[3] = {40, 95, 55};
  float canopy[3] = {30, 70, 45};
};

struct WorldParams {
  std::string name;  // preset name or file stem
  VehicleParams vehicle;
  CameraParams camera;
  double control_rate_hz = 10.0;
  double tile_size_m = 20.0;
  std::vector<Population> populations;
  double clear_radius_m = 3.0;  // no procedural obstacle within this distance of the origin
  bool arena = false;           // flights end at the goal
  Appearance appearance;
  Validity is_valid() const;
};

// An arena scenario: start, goal and obstacles (ids unique within the world).
struct Scenario {
  std::string name;
  double start_x_m = 0.0, start_y_m = 0.0;
  double goal_x_m = 6.0, goal_y_m = 0.0;
  std::vector<Obstacle> obstacles;
};

// Statistics measured from generated tiles (for `sim info` and the density tests).
struct WorldStats {
  double area_m2 = 0.0;
  int tiles = 0;
  double per_m2[kObstacleKindCount] = {};  // obstacles per square metre, by kind
  double large_trees_per_m2 = 0.0;         // trees with radius >= 0.1 m
  double thin_trees_per_m2 = 0.0;
  double mean_trunk_radius_m = 0.0;
  double mean_thin_radius_m = 0.0;
};

class World {
 public:
  // Names of the presets: arena, park, park-test, dense.
  static std::vector<std::string> preset_names();
  // The preset's parameters (appearance drawn from the seed). Throws Error on an unknown name.
  static World from_preset(const std::string& name, std::uint64_t seed);
  // Reads a YAML world file (schema: docs/worlds.md). Throws Error naming the file and field.
  static World from_yaml_file(const std::string& path, std::uint64_t seed);
  // Parses YAML text; `source` names it in errors.
  static World from_yaml_string(const std::string& text, std::uint64_t seed,
                                const std::string& source = "world");
  // "dense" or a path ending in .yaml/.yml.
  static World load(const std::string& preset_or_file, std::uint64_t seed);
  // The same world seen through another camera (a wide view); the obstacles, textures' seed and
  // everything else stay. Throws Error when `camera` is invalid.
  World with_camera(const CameraParams& camera) const;
  // From parameters and explicit lists (tests). Throws Error when params are invalid.
  World(WorldParams params, std::vector<Obstacle> obstacles, std::vector<Scenario> scenarios,
        std::uint64_t seed);

  const WorldParams& params() const { return *params_; }
  std::uint64_t seed() const { return seed_; }
  const std::vector<Obstacle>& explicit_obstacles() const { return *explicit_; }
  int scenario_count() const { return static_cast<int>(scenarios_->size()); }
  // Scenario by index in [0, scenario_count()).
  const Scenario& scenario(int index) const;

  // Appends to `out` (cleared first) every obstacle whose footprint (crown included when
  // `visual`) touches `rect`: procedural, explicit, and scenario `scenario` if >= 0.
  // Cost: a few microseconds per tile touched.
  void obstacles_in(const Rect& rect, std::vector<Obstacle>& out, int scenario = -1,
                    bool visual = false) const;
  void obstacles_in(double xmin, double xmax, double ymin, double ymax, std::vector<Obstacle>& out,
                    int scenario = -1) const {
    obstacles_in(Rect{xmin, xmax, ymin, ymax}, out, scenario, false);
  }

  // Procedural obstacles of tile (tx, ty) covering [tx, tx+1) x [ty, ty+1) tile sizes, anchored
  // inside it (their footprints may reach into neighbouring tiles by up to max_reach_m()).
  void tile_obstacles(std::int64_t tx, std::int64_t ty, std::vector<Obstacle>& out) const;
  // Largest distance from a procedural obstacle's anchor to its visual footprint (m).
  double max_reach_m() const { return max_reach_m_; }
  // Measures statistics over the tiles covering [-half, half]^2 metres (clear zone included).
  WorldStats measure(double half_size_m) const;

 private:
  std::shared_ptr<const WorldParams> params_;
  std::shared_ptr<const std::vector<Obstacle>> explicit_;
  std::shared_ptr<const std::vector<Scenario>> scenarios_;
  std::uint64_t seed_ = 0;
  double max_reach_m_ = 0.0;
};

// The wide camera (beyond the paper, docs/beyond.md): `views` pinhole views side by side spanning
// hfov_deg in all. Off (hfov_deg 0) leaves the world's camera as it is.
struct WideView {
  double hfov_deg = 0.0;
  int views = 3;
  bool on() const { return hfov_deg > 0.0; }
};

// World::load(preset_or_file, seed), seen through `view` when it is on (the world's camera size
// and rate, the view's field of view). Throws Error naming the world and the camera field.
World load_world(const std::string& preset_or_file, std::uint64_t seed, const WideView& view);

// The appearance of a world in the given style ("forest", "park", "arena") drawn from the seed.
Appearance make_appearance(const std::string& style, std::uint64_t seed);

}  // namespace forestpilot::sim
