// The camera renderer of the embedded simulator.
//
// The scene is vertical cylinders (trunks, poles), ellipsoids (crowns, foliage, bushes, rocks),
// slanted thin cylinders (branches) and boards over a ground plane, under a sky or a leaf canopy.
// A general ray tracer wastes that structure; this renderer works in two passes:
//   1. columns: for the level camera (roll removed), each image column is a vertical plane
//      through the camera. Obstacles near the view wedge are splatted front to back into the
//      columns they can touch; each hit becomes a span of rows [top, bot) with its depth, id and
//      shading, and a column stops accepting spans hidden behind what it already holds.
//   2. pixels: each pixel of the rolled camera is rotated into the level image (the camera roll is
//      a rotation about the optical axis, exact for a pinhole), and takes the nearest span of its
//      level column that covers its row, or the ground plane below the horizon, or sky/canopy.
// Approximations (documented, small for this scene): pitch is zero; ellipsoids and branches are
// drawn with their cut by the column plane (silhouette at the centre's depth); crowns and foliage
// are opaque; textures are sampled nearest-texel with two ground mip levels.
//
// Cost: about 1 ms per 320x240 frame in `dense` on one core (bench/sim_bench.cpp measures it).
// Renderer is immutable after construction (textures depend only on the world's seed) and can be
// shared by threads; each thread passes its own RenderScratch.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <unordered_map>
#include <vector>

#include "forestpilot/sim/world.hpp"

namespace forestpilot::sim {

// Where the camera is: position (m), heading and roll (rad, REP 103; roll positive = right side
// down). The camera looks along the heading, level apart from the roll.
struct CameraPose {
  double x_m = 0.0, y_m = 0.0, z_m = 1.5;
  double yaw_rad = 0.0;
  double roll_rad = 0.0;
};

// Per-caller cache of procedural tiles (not thread-safe; one per thread or vehicle).
class TileCache {
 public:
  explicit TileCache(std::size_t capacity_tiles = 512) : capacity_(capacity_tiles) {}
  // The procedural obstacles of tile (tx, ty) of `world` (generated on first use).
  const std::vector<Obstacle>& tile(const World& world, std::int64_t tx, std::int64_t ty);
  // Like World::obstacles_in, through the cache.
  void obstacles_in(const World& world, const Rect& rect, std::vector<Obstacle>& out,
                    int scenario = -1, bool visual = false);

 private:
  std::size_t capacity_;
  const World* world_ = nullptr;
  std::unordered_map<std::uint64_t, std::vector<Obstacle>> tiles_;
};

// One pinhole camera of a frame: a strip of the frame [x0, x0 + width) looking yaw_offset_rad to
// the left of the body's heading. The paper's camera is one view; a wide camera (CameraParams::
// views > 1) is that many views side by side, each with its share of the field of view.
struct PinholeView {
  int x0 = 0;
  int width = 0;
  double focal_px = 0.0;
  double yaw_offset_rad = 0.0;
};
std::vector<PinholeView> camera_views(const CameraParams& camera);
// The same into `out` (cleared first; no allocation once it has the capacity).
void camera_views(const CameraParams& camera, std::vector<PinholeView>& out);

// Mutable working memory of one render call sequence (reused, so frames do not allocate).
struct RenderScratch {
  struct Span {
    float top = 0.f, bot = 0.f;  // level-image rows, b' = row offset from the principal point (px)
    float depth_m = 0.f;         // forward depth (m)
    std::int32_t id = 0;
    const std::uint8_t* tex = nullptr;  // texture column, 512 texels along z
    float v0 = 0.f, dv = 0.f;           // texel index = v0 + b' * dv
    float a[3] = {}, b[3] = {};         // colour = a * texel + b
  };
  static constexpr int kMaxSpans = 24;
  std::vector<Span> spans;                         // kMaxSpans per column
  std::vector<int> count;                          // spans per column
  std::vector<float> occ_top, occ_depth;           // per column: occluded below occ_top
  std::vector<float> sky_top, sky_bot, sky_depth;  // per column: occluded interval in the air
  std::vector<double> dir_x, dir_y;                // column ray direction, forward component 1
  std::vector<int> sky_u;
  std::vector<double> dir_len, inv_len;  // |direction| and its inverse per column
  std::vector<float> haze_lut;
  double haze_key[2] = {-1.0, -1.0};    // (range, haze distance) the LUT was built for
  std::vector<std::uint8_t> owner;      // span index per level row (0xFF = none)
  std::vector<float> row_d, row_h;      // per level row: ground or canopy depth, haze
  std::vector<int> row_e;               // per level row: sky elevation index
  std::vector<std::uint8_t> level_bgr;  // level image, column-major
  std::vector<float> level_depth;
  std::vector<std::int32_t> level_id;
  std::vector<PinholeView> views;  // of the camera, per frame
  TileCache tiles;
};

struct RenderBuffers {
  cv::Mat* depth_m = nullptr;  // CV_32FC1 forward depth (m), +inf for sky
  cv::Mat* ids = nullptr;      // CV_32SC1 obstacle id, 0 for ground, sky, walls
};

class Renderer {
 public:
  // Builds the textures for `world` (10-50 ms; build one per world and share it between
  // vehicles and threads). The world must outlive the renderer.
  explicit Renderer(const World& world);

  // Renders the view from `pose` into `frame` (CV_8UC3 BGR of the world's camera size,
  // reallocated only when the size differs) and the requested ground-truth buffers. Obstacles of
  // scenario `scenario` are included when >= 0. `noise_index` selects the sensor noise pattern
  // (e.g. the frame index): the same inputs give bit-identical outputs.
  void render(const CameraPose& pose, int scenario, std::uint64_t noise_index,
              RenderScratch& scratch, cv::Mat& frame, const RenderBuffers& buffers = {}) const;

  const World& world() const { return *world_; }

  struct Textures;

 private:
  // One view into its strip of the frame (and of the requested buffers), without sensor effects.
  void render_pinhole(const CameraPose& pose, const PinholeView& view, int scenario,
                      RenderScratch& scratch, cv::Mat& frame, cv::Mat* depth_m, cv::Mat* ids) const;
  // Sensor noise and stream compression over the whole frame.
  void add_sensor_effects(std::uint64_t noise_index, cv::Mat& frame) const;

  const World* world_;
  std::shared_ptr<const Textures> tex_;
  double max_top_m_ = 0.0;  // height of the tallest procedural obstacle (m)
};

}  // namespace forestpilot::sim
