#include "forestpilot/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "forestpilot/core/rng.hpp"

namespace forestpilot::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kTexU = 64;     // texels around a column texture
constexpr int kTexV = 512;    // texels along z
constexpr int kGround = 512;  // fine ground texture side (texels of 1/16 m)
constexpr int kPatch = 256;   // ground patch texture side (texels of 0.5 m)
constexpr int kCanopy = 256;  // canopy texture side (texels of 0.25 m)
constexpr float kNear_m = 0.05f;

// Periodic fractal value noise in [0, 1], row-major w x h, lattice cx x cy cells at the first
// octave, doubling per octave. `partial` receives the sum after `partial_octaves` (a blurred copy).
std::vector<float> fbm(int w, int h, int cx, int cy, int octaves, double persistence, Rng& rng,
                       std::vector<float>* partial = nullptr, int partial_octaves = 1) {
  std::vector<float> out(static_cast<std::size_t>(w) * h, 0.f);
  double amp = 1.0, total = 0.0;
  std::vector<int> x0(static_cast<std::size_t>(w)), x1(static_cast<std::size_t>(w));
  std::vector<float> tx(static_cast<std::size_t>(w));
  for (int o = 0; o < octaves; ++o) {
    const int gx = cx << o, gy = cy << o;
    std::vector<float> lat(static_cast<std::size_t>(gx) * gy);
    for (auto& v : lat) v = static_cast<float>(rng.uniform());
    // interpolation indices and smoothstep weights are the same for every row
    for (int x = 0; x < w; ++x) {
      const double fx = static_cast<double>(x) * gx / w;
      const int ix = static_cast<int>(fx);
      const double t = fx - ix;
      x0[static_cast<std::size_t>(x)] = ix % gx;
      x1[static_cast<std::size_t>(x)] = (ix + 1) % gx;
      tx[static_cast<std::size_t>(x)] = static_cast<float>(t * t * (3 - 2 * t));
    }
    const auto a = static_cast<float>(amp);
    for (int y = 0; y < h; ++y) {
      const double fy = static_cast<double>(y) * gy / h;
      const int iy = static_cast<int>(fy);
      double ty = fy - iy;
      ty = ty * ty * (3 - 2 * ty);
      const float wy = static_cast<float>(ty);
      const float* r0 = &lat[static_cast<std::size_t>(iy % gy) * gx];
      const float* r1 = &lat[static_cast<std::size_t>((iy + 1) % gy) * gx];
      float* row = &out[static_cast<std::size_t>(y) * w];
      for (int x = 0; x < w; ++x) {
        const auto xi = static_cast<std::size_t>(x);
        const float t = tx[xi];
        const float v0 = r0[x0[xi]] + (r0[x1[xi]] - r0[x0[xi]]) * t;
        const float v1 = r1[x0[xi]] + (r1[x1[xi]] - r1[x0[xi]]) * t;
        row[x] += a * (v0 + (v1 - v0) * wy);
      }
    }
    total += amp;
    amp *= persistence;
    if (partial && o + 1 == partial_octaves) {
      *partial = out;
      for (auto& v : *partial) v = static_cast<float>(v / total);
    }
  }
  for (auto& v : out) v = static_cast<float>(v / total);
  return out;
}

// Maps values to [lo, hi]: mean - 2 std to lo, mean + 2 std to hi (clamped), so that the
// averaging of octaves does not wash out the contrast.
std::vector<std::uint8_t> to_u8(const std::vector<float>& v, double lo, double hi) {
  double mean = 0.0, sq = 0.0;
  for (const float x : v) mean += x;
  mean /= static_cast<double>(v.size());
  for (const float x : v) sq += (x - mean) * (x - mean);
  const double sd = std::max(1e-6, std::sqrt(sq / static_cast<double>(v.size())));
  std::vector<std::uint8_t> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double t = std::clamp((v[i] - mean) / (4.0 * sd) + 0.5, 0.0, 1.0);
    out[i] = static_cast<std::uint8_t>(std::clamp(lo + (hi - lo) * t, 0.0, 255.0));
  }
  return out;
}

// Maps values in [0, 1] linearly to [lo, hi].
std::vector<std::uint8_t> unit_to_u8(const std::vector<float>& v, double lo, double hi) {
  std::vector<std::uint8_t> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    out[i] = static_cast<std::uint8_t>(std::clamp(lo + (hi - lo) * v[i], 0.0, 255.0));
  return out;
}

// Box blur along v of a u-major column texture (mip level for distant surfaces).
std::vector<std::uint8_t> blur_v(const std::vector<std::uint8_t>& t, int radius) {
  std::vector<std::uint8_t> out(t.size());
  for (int u = 0; u < kTexU; ++u) {
    for (int v = 0; v < kTexV; ++v) {
      int sum = 0;
      for (int k = -radius; k <= radius; ++k)
        sum += t[static_cast<std::size_t>(u) * kTexV + ((v + k) & (kTexV - 1))];
      out[static_cast<std::size_t>(u) * kTexV + v] =
          static_cast<std::uint8_t>(sum / (2 * radius + 1));
    }
  }
  return out;
}

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.f, 1.f);
  return t * t * (3.f - 2.f * t);
}

inline std::uint8_t sat(float v) {
  return static_cast<std::uint8_t>(v <= 0.f ? 0.f : (v >= 255.f ? 255.f : v + 0.5f));
}

}  // namespace

// Textures: 8-bit, 128 = the surface's own colour. Column textures are u-major (kTexU x kTexV).
struct Renderer::Textures {
  enum Column { bark, leaves, metal, board, rock, camo, kColumns };
  std::vector<std::uint8_t> column[kColumns][2];  // [kind][mip level]
  float texels_per_m[kColumns] = {40, 24, 40, 40, 40, 12};
  std::vector<std::uint8_t> ground_fine, ground_blur, ground_patch, canopy, clouds;
  int canopy_threshold = 0;  // texels below it are leaves; 256 = closed ceiling

  cv::Mat noise_pos, noise_neg;  // 8-bit planes of (H + 64) x 3 (W + 64): |noise| split by sign
};

namespace {

// ---- the textures, built once per world (Renderer::Renderer draws them in this order) ----

// The column textures of the obstacles, each with its blurred copy for distant surfaces.
void make_column_textures(Renderer::Textures& t, Rng& rng) {
  using Textures = Renderer::Textures;
  // bark: vertical fissures (ridged noise stretched along z) over fine grain
  {
    auto fiss = fbm(kTexV, kTexU, 24, 10, 3, 0.5, rng);
    auto grain = fbm(kTexV, kTexU, 128, 32, 2, 0.6, rng);
    std::vector<float> v(fiss.size());
    for (std::size_t i = 0; i < v.size(); ++i)
      v[i] = 0.65f * (1.f - std::abs(2.f * fiss[i] - 1.f)) + 0.35f * grain[i];
    t.column[Textures::bark][0] = to_u8(v, 45, 200);
  }
  {
    auto a = fbm(kTexV, kTexU, 48, 8, 4, 0.6, rng);
    t.column[Textures::leaves][0] = to_u8(a, 40, 215);
  }
  {
    auto a = fbm(kTexV, kTexU, 16, 4, 2, 0.5, rng);
    t.column[Textures::metal][0] = to_u8(a, 110, 145);
  }
  {
    auto a = fbm(kTexV, kTexU, 64, 8, 2, 0.5, rng);
    auto b = to_u8(a, 115, 140);
    // dark rows like lettering
    for (int u = 0; u < kTexU; ++u)
      for (int v = 0; v < kTexV; ++v)
        if ((v % 12) < 3 && u > 8 && u < 56) b[static_cast<std::size_t>(u) * kTexV + v] = 60;
    t.column[Textures::board][0] = b;
  }
  {
    auto a = fbm(kTexV, kTexU, 64, 16, 4, 0.65, rng);
    t.column[Textures::rock][0] = to_u8(a, 60, 190);
  }
  {
    auto a = fbm(kTexV, kTexU, 24, 6, 3, 0.5, rng);
    std::vector<float> q(a.size());
    for (std::size_t i = 0; i < a.size(); ++i)
      q[i] = a[i] < 0.4f ? 0.f : (a[i] < 0.5f ? 0.45f : (a[i] < 0.6f ? 0.75f : 1.f));
    t.column[Textures::camo][0] = unit_to_u8(q, 55, 190);
  }
  for (int k = 0; k < Textures::kColumns; ++k) t.column[k][1] = blur_v(t.column[k][0], 6);
}

// The ground: leaf litter / soil grain (and its blurred level), and large patches of grass or moss.
void make_ground_textures(Renderer::Textures& t, Rng& rng) {
  std::vector<float> partial;
  auto g = fbm(kGround, kGround, 16, 16, 5, 0.6, rng, &partial, 2);
  t.ground_fine = to_u8(g, 50, 200);
  t.ground_blur = to_u8(partial, 95, 160);
  auto p = fbm(kPatch, kPatch, 8, 8, 3, 0.5, rng);
  std::vector<float> q(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) q[i] = smoothstep(0.4f, 0.6f, p[i]);
  t.ground_patch = unit_to_u8(q, 0, 255);
}

// Above: the canopy, leaf clumps with sky holes, thresholded so that `canopy_coverage` of it is
// leaves; and the clouds, `cloud_cover` of the sky.
void make_sky_textures(Renderer::Textures& t, Rng& rng, const Appearance& ap) {
  {
    auto c = fbm(kCanopy, kCanopy, 16, 16, 4, 0.55, rng);
    t.canopy = to_u8(c, 0, 255);
    std::vector<std::uint8_t> sorted = t.canopy;
    std::sort(sorted.begin(), sorted.end());
    const double cov = ap.canopy_coverage;
    const auto k = static_cast<std::size_t>(std::clamp(cov, 0.0, 1.0) * (sorted.size() - 1));
    t.canopy_threshold = cov <= 0.0 ? 0 : (cov >= 1.0 ? 256 : static_cast<int>(sorted[k]));
  }
  {
    auto c = fbm(512, 128, 16, 4, 4, 0.55, rng);
    const float cover = static_cast<float>(ap.cloud_cover);
    std::vector<float> q(c.size());
    for (std::size_t i = 0; i < c.size(); ++i)
      q[i] = smoothstep(1.f - cover, 1.15f - 0.6f * cover, c[i]);
    t.clouds = unit_to_u8(q, 0, 255);
  }
}

// The sensor noise planes, when the camera has noise: a table of normal draws spread over the
// planes by a hash of the position, split by sign.
void make_sensor_noise(Renderer::Textures& t, Rng& rng, const CameraParams& cam) {
  const double sd = cam.noise_stddev;
  if (!(sd > 0.0)) return;
  const int nh = cam.height + 64, nw = 3 * (cam.width + 64);
  t.noise_pos = cv::Mat::zeros(nh, nw, CV_8UC1);
  t.noise_neg = cv::Mat::zeros(nh, nw, CV_8UC1);
  std::vector<int> table(4096);
  for (auto& v : table)
    v = static_cast<int>(std::clamp(std::lround(rng.normal() * sd), -100L, 100L));
  const std::uint64_t salt = rng.next();
  for (int r = 0; r < nh; ++r) {
    auto* pp = t.noise_pos.ptr<std::uint8_t>(r);
    auto* pn = t.noise_neg.ptr<std::uint8_t>(r);
    for (int c = 0; c < nw; ++c) {
      std::uint64_t k =
          (static_cast<std::uint64_t>(r) << 32 | static_cast<std::uint64_t>(c)) ^ salt;
      k ^= k >> 33;
      k *= 0xff51afd7ed558ccdULL;
      k ^= k >> 33;
      const int v = table[k & 4095];
      (v >= 0 ? pp : pn)[c] = static_cast<std::uint8_t>(std::abs(v));
    }
  }
}

// The tallest thing a procedural tile can hold (trees with their crowns), m.
double tallest_procedural_top_m(const WorldParams& wp) {
  double top = 0.0;
  for (const auto& p : wp.populations)
    top = std::max(top, p.kind == ObstacleKind::tree
                            ? p.height_max_m + 0.5 * (9.0 * p.radius_max_m + 1.5) + 1.0
                            : p.height_max_m + p.length_max_m + 1.0);
  return top;
}

}  // namespace

Renderer::Renderer(const World& world) : world_(&world) {
  auto t = std::make_shared<Textures>();
  Rng rng(world.seed(), "render/textures");
  make_column_textures(*t, rng);
  make_ground_textures(*t, rng);
  make_sky_textures(*t, rng, world.params().appearance);
  make_sensor_noise(*t, rng, world.params().camera);
  tex_ = std::move(t);
  max_top_m_ = tallest_procedural_top_m(world.params());
}

std::vector<PinholeView> camera_views(const CameraParams& camera) {
  std::vector<PinholeView> views;
  camera_views(camera, views);
  return views;
}

void camera_views(const CameraParams& camera, std::vector<PinholeView>& views) {
  views.clear();
  // the paper's camera: exactly its pinhole, so that its frames are those of a one-view renderer
  if (camera.views <= 1) {
    views.push_back({0, camera.width, camera.focal_px(), 0.0});
    return;
  }
  const int n = camera.views;
  const double hfov = camera.hfov_deg * kPi / 180.0;
  for (int i = 0; i < n; ++i) {
    PinholeView v;
    // strip edges at the nearest columns, so that the strips are symmetric about the centre
    const auto edge = [&](int k) { return (2 * k * camera.width + n) / (2 * n); };
    v.x0 = edge(i);
    v.width = edge(i + 1) - v.x0;
    // the strip's share of the field of view, and where its axis points (+ = left of forward;
    // the frame's left edge is the most positive angle)
    const double share = hfov * v.width / camera.width;
    const double centre_u = v.x0 + 0.5 * v.width;
    v.yaw_offset_rad = 0.5 * hfov - hfov * centre_u / camera.width;
    v.focal_px = 0.5 * v.width / std::tan(0.5 * share);
    views.push_back(v);
  }
}

// ---- tile cache ----

const std::vector<Obstacle>& TileCache::tile(const World& world, std::int64_t tx, std::int64_t ty) {
  if (world_ != &world) {
    tiles_.clear();
    world_ = &world;
  }
  const std::uint64_t key =
      (static_cast<std::uint64_t>(tx) << 32) ^ (static_cast<std::uint64_t>(ty) & 0xffffffffULL);
  auto it = tiles_.find(key);
  if (it != tiles_.end()) return it->second;
  if (tiles_.size() >= capacity_) tiles_.clear();
  auto& v = tiles_[key];
  world.tile_obstacles(tx, ty, v);
  return v;
}

void TileCache::obstacles_in(const World& world, const Rect& rect, std::vector<Obstacle>& out,
                             int scenario, bool visual) {
  out.clear();
  const auto touches = [&](const Obstacle& o) {
    return (visual ? o.visual_footprint() : o.footprint()).intersects(rect);
  };
  for (const auto& o : world.explicit_obstacles())
    if (touches(o)) out.push_back(o);
  if (scenario >= 0)
    for (const auto& o : world.scenario(scenario).obstacles)
      if (touches(o)) out.push_back(o);
  const WorldParams& p = world.params();
  if (p.populations.empty()) return;
  const double t = p.tile_size_m, m = world.max_reach_m();
  const auto tx0 = static_cast<std::int64_t>(std::floor((rect.xmin - m) / t));
  const auto tx1 = static_cast<std::int64_t>(std::floor((rect.xmax + m) / t));
  const auto ty0 = static_cast<std::int64_t>(std::floor((rect.ymin - m) / t));
  const auto ty1 = static_cast<std::int64_t>(std::floor((rect.ymax + m) / t));
  for (std::int64_t tx = tx0; tx <= tx1; ++tx)
    for (std::int64_t ty = ty0; ty <= ty1; ++ty)
      for (const auto& o : tile(world, tx, ty))
        if (touches(o)) out.push_back(o);
}

// ---- one frame ----

namespace {

using Span = RenderScratch::Span;

struct FrameSetup {
  const Renderer::Textures* tex;
  const Appearance* ap;
  RenderScratch* s;
  double f, cam_x, cam_y, cam_z;
  double fwd_x, fwd_y, left_x, left_y;
  double range_m;
  double bmax;
  int A0, NC;
  float light_x, light_y, light_z;       // unit vector towards the sun
  float haze_inv;                        // 1 / haze distance
  const float* haze_lut = nullptr;       // haze share by distance, kHazeLut steps up to 2 x range
  float haze_lut_scale = 0.f;            // entries per metre
  float obj_top = 0.f, obj_depth = 0.f;  // bounds of the obstacle being splatted
  double wedge_tan = 0.0, wedge_sec = 0.0;  // half-angle of the level view wedge
  int pre_c0 = -1, pre_c1 = -1;           // column range of the current primitive, if already known
  double cos_roll = 0.0, sin_roll = 0.0;  // of the camera's roll
  int width = 0, height = 0;              // of the view's strip of the frame (px)
  int R0 = 0, NR = 0;  // level image: NR rows, row r at b' = r - R0 + 0.5 (prepare_level_rows)
};

// Haze share at a distance: 1 - exp(-d / haze distance), faded to 1 over the last 30% of the
// draw distance so that nothing pops in at the far end.
float haze_of(const FrameSetup& fs, double euclid_m) {
  const float d = static_cast<float>(euclid_m);
  const float h = 1.f - std::exp(-d * fs.haze_inv);
  const auto far = static_cast<float>(fs.range_m);
  return std::max(h, smoothstep(0.7f * far, far, d));
}

// Adds span `sp` to column c if it is not hidden; `grounded` when it reaches down to the ground.
void add_span(const FrameSetup& fs, int c, Span sp, bool grounded) {
  RenderScratch& s = *fs.s;
  const auto cs = static_cast<std::size_t>(c);
  if (sp.bot <= sp.top) return;
  // each column knows two occluded row intervals, each valid behind its depth: everything below
  // occ_top (a trunk and what hangs on it, down to the nearer ground), and one interval in the air
  // [sky_top, sky_bot] (crowns, foliage). Hidden parts of the new span are clipped away.
  float& occ_top = s.occ_top[cs];
  float& occ_depth = s.occ_depth[cs];
  float& sky_top = s.sky_top[cs];
  float& sky_bot = s.sky_bot[cs];
  float& sky_depth = s.sky_depth[cs];
  if (sp.depth_m >= occ_depth && sp.bot > occ_top) sp.bot = occ_top;
  if (sp.depth_m >= sky_depth && sp.top >= sky_top && sp.top < sky_bot) sp.top = sky_bot;
  if (sp.depth_m >= sky_depth && sp.bot <= sky_bot && sp.bot > sky_top) sp.bot = sky_top;
  if (sp.bot <= sp.top) return;
  const auto lim = static_cast<float>(fs.bmax + 1.0);
  sp.top = std::max(sp.top, -lim);
  sp.bot = std::min(sp.bot, lim);
  if (sp.bot <= sp.top) return;
  Span* col = &s.spans[cs * RenderScratch::kMaxSpans];
  int& n = s.count[cs];
  if (n == RenderScratch::kMaxSpans) {
    if (sp.depth_m >= col[n - 1].depth_m) return;
    --n;
  }
  int k = n;
  while (k > 0 && col[k - 1].depth_m > sp.depth_m) {
    col[k] = col[k - 1];
    --k;
  }
  col[k] = sp;
  ++n;
  if (grounded || sp.bot >= occ_top) {
    occ_top = std::min(occ_top, sp.top);
    occ_depth = std::max(occ_depth, sp.depth_m);
  } else if (sp.top <= sky_bot && sp.bot >= sky_top) {
    sky_top = std::min(sky_top, sp.top);
    sky_bot = std::max(sky_bot, sp.bot);
    sky_depth = std::max(sky_depth, sp.depth_m);
  } else if (sp.bot - sp.top > sky_bot - sky_top) {
    sky_top = sp.top;
    sky_bot = sp.bot;
    sky_depth = sp.depth_m;
  }
  if (sky_bot >= occ_top && sky_top < occ_top) {
    occ_top = sky_top;
    occ_depth = std::max(occ_depth, sky_depth);
  }
}

constexpr int kHazeLut = 2048;

float haze_fast(const FrameSetup& fs, double euclid_m) {
  const double i = euclid_m * fs.haze_lut_scale;
  return i >= kHazeLut - 1 ? 1.f : fs.haze_lut[static_cast<int>(i)];
}

// True when a span with this top row and depth would be hidden in column c.
inline bool hidden(const FrameSetup& fs, int c, float top, float depth) {
  const auto cs = static_cast<std::size_t>(c);
  return top >= fs.s->occ_top[cs] && depth >= fs.s->occ_depth[cs];
}

// Shading of a span: base colour (BGR 0..255) lit by `light`, hazed at euclidean distance.
void shade(const FrameSetup& fs, Span& sp, const float* base, float light, double euclid_m,
           int tex_kind, int u, const Renderer::Textures& tex) {
  const float h = haze_fast(fs, euclid_m);
  for (int k = 0; k < 3; ++k) {
    sp.a[k] = base[k] * light * (1.f - h) / 128.f;
    sp.b[k] = fs.ap->haze[k] * h;
  }
  const float kt = tex.texels_per_m[tex_kind];
  const double texels_per_row = sp.depth_m * kt / fs.f;
  const int mip = texels_per_row > 1.5 ? 1 : 0;
  sp.tex = tex.column[tex_kind][mip].data() + static_cast<std::size_t>(u & (kTexU - 1)) * kTexV;
  sp.v0 = static_cast<float>(fs.cam_z * kt) + 4096.f;
  sp.dv = static_cast<float>(-sp.depth_m * kt / fs.f);
}

struct Look {
  float base[3];
  int tex;
};

Look look_of(const Obstacle& o, const Appearance& ap, bool crown) {
  Look l{};
  const std::uint32_t h = o.look;
  const float bright = 0.75f + 0.5f * static_cast<float>(h & 255) / 255.f;
  const float shift = (static_cast<float>((h >> 8) & 255) / 255.f - 0.5f) * 0.25f;
  const auto tint = [&](const float* c) {
    l.base[0] = c[0] * bright * (1.f - shift);
    l.base[1] = c[1] * bright;
    l.base[2] = c[2] * bright * (1.f + shift);
  };
  switch (o.kind) {
    case ObstacleKind::tree:
      if (crown) {
        tint(ap.leaves);
        l.tex = Renderer::Textures::leaves;
      } else if (((h >> 16) & 15) == 0) {  // a birch now and then
        const float birch[3] = {185, 195, 200};
        tint(birch);
        l.tex = Renderer::Textures::bark;
      } else {
        tint(ap.bark);
        l.tex = Renderer::Textures::bark;
      }
      break;
    case ObstacleKind::branch: {
      const float c[3] = {ap.bark[0] * 0.85f, ap.bark[1] * 0.85f, ap.bark[2] * 0.85f};
      tint(c);
      l.tex = Renderer::Textures::bark;
      break;
    }
    case ObstacleKind::foliage:
      tint(ap.leaves);
      l.tex = Renderer::Textures::leaves;
      break;
    case ObstacleKind::bush: {
      const float c[3] = {ap.leaves[0] * 0.8f, ap.leaves[1] * 0.85f, ap.leaves[2] * 0.8f};
      tint(c);
      l.tex = Renderer::Textures::leaves;
      break;
    }
    case ObstacleKind::rock: {
      const float c[3] = {118, 122, 125};
      tint(c);
      l.tex = Renderer::Textures::rock;
      break;
    }
    case ObstacleKind::pole: {
      const float metal[3] = {150, 150, 155}, wood[3] = {60, 85, 105};
      tint(((h >> 16) & 1) ? metal : wood);
      l.tex = Renderer::Textures::metal;
      break;
    }
    case ObstacleKind::sign: {
      static const float colours[5][3] = {
          {40, 200, 230}, {225, 225, 225}, {45, 45, 200}, {160, 90, 30}, {40, 80, 120}};
      const float* c = colours[((h >> 16) & 0xffff) % 5];
      for (int k = 0; k < 3; ++k) l.base[k] = c[k];
      l.tex = Renderer::Textures::board;
      break;
    }
  }
  return l;
}

// Column range [c0, c1] that a circle of radius `rad` around (px, py) can touch; false if none.
// The tangents from the camera bound it (no trigonometry).
bool column_range(const FrameSetup& fs, double px, double py, double rad, int& c0, int& c1) {
  const double rx = px - fs.cam_x, ry = py - fs.cam_y;
  const double df = rx * fs.fwd_x + ry * fs.fwd_y;
  const double dl = rx * fs.left_x + ry * fs.left_y;
  if (df + rad < kNear_m || df - rad > fs.range_m) return false;
  const double d2 = df * df + dl * dl;
  if (d2 <= (rad + kNear_m) * (rad + kNear_m)) {
    c0 = 0;
    c1 = fs.NC - 1;
    return true;
  }
  const double d = std::sqrt(d2);
  const double ux = df / d, uy = dl / d;
  const double sa = rad / d, ca = std::sqrt(1.0 - sa * sa);
  // left tangent (rotated +alpha) gives the smallest a' = -f dl / df, the right one the largest
  const double lx = ux * ca - uy * sa, ly = ux * sa + uy * ca;
  const double qx = ux * ca + uy * sa, qy = -ux * sa + uy * ca;
  const double big = 1e9;
  const double a_lo = lx > 1e-9 ? -fs.f * ly / lx : -big;
  const double a_hi = qx > 1e-9 ? -fs.f * qy / qx : big;
  if (lx <= 1e-9 && qx <= 1e-9 && df <= 0.0) return false;
  const double c_lo = a_lo + fs.A0, c_hi = a_hi + fs.A0;
  if (c_hi < 0.0 || c_lo > fs.NC - 1 || c_lo > c_hi) return false;
  c0 = std::max(0, static_cast<int>(std::floor(std::max(c_lo, -1.0))));
  c1 = std::min(fs.NC - 1, static_cast<int>(std::floor(std::min(c_hi, fs.NC + 1.0))));
  return c0 <= c1;
}

// Fast atan2 (error < 0.005 rad), for texture coordinates only.
inline double fast_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay), mn = std::min(ax, ay);
  if (mx == 0.0) return 0.0;
  const double a = mn / mx, s2 = a * a;
  double r = ((-0.0464964749 * s2 + 0.15931422) * s2 - 0.327622764) * s2 * a + a;
  if (ay > ax) r = 1.57079637 - r;
  if (x < 0.0) r = 3.14159274 - r;
  return y < 0.0 ? -r : r;
}

// True when column c already hides everything of the obstacle being splatted (whose highest
// image row is at least fs.obj_top and nearest depth at least fs.obj_depth).
bool closed(const FrameSetup& fs, int c) {
  const auto cs = static_cast<std::size_t>(c);
  return fs.s->occ_top[cs] <= fs.obj_top && fs.s->occ_depth[cs] <= fs.obj_depth;
}

void splat_cylinder(const FrameSetup& fs, const Obstacle& o, double cx, double cy, double r,
                    double z0, double z1, const Look& look) {
  int c0 = 0, c1 = 0;
  if (fs.pre_c0 >= 0) {
    c0 = fs.pre_c0;
    c1 = fs.pre_c1;
  } else if (!column_range(fs, cx, cy, r, c0, c1)) {
    return;
  }
  const RenderScratch& s = *fs.s;
  const double ox = fs.cam_x - cx, oy = fs.cam_y - cy;
  const double cc = ox * ox + oy * oy - r * r;
  if (cc <= 0.0) return;  // camera inside
  const float amb = static_cast<float>(fs.ap->ambient);
  for (int c = c0; c <= c1; ++c) {
    if (closed(fs, c)) continue;
    const double dx = s.dir_x[static_cast<std::size_t>(c)],
                 dy = s.dir_y[static_cast<std::size_t>(c)];
    const double a = dx * dx + dy * dy, b = dx * ox + dy * oy;
    const double disc = b * b - a * cc;
    if (disc < 0.0) continue;
    const double t = (-b - std::sqrt(disc)) / a;
    if (t < kNear_m) continue;
    const double nx = (ox + t * dx) / r, ny = (oy + t * dy) / r;
    Span sp;
    sp.depth_m = static_cast<float>(t);
    sp.top = static_cast<float>((fs.cam_z - z1) * fs.f / t);
    if (hidden(fs, c, sp.top, sp.depth_m)) continue;
    sp.bot = static_cast<float>((fs.cam_z - z0) * fs.f / t);
    sp.id = o.id;
    const float diff =
        std::max(0.f, static_cast<float>(nx) * fs.light_x + static_cast<float>(ny) * fs.light_y);
    const float light = amb + (1.f - amb) * 1.3f * diff;
    const double ang = fast_atan2(ny, nx);
    const int u = static_cast<int>((ang / (2.0 * kPi) + 0.5) * kTexU * std::max(1.0, r * 8.0)) +
                  static_cast<int>(o.look >> 20);
    shade(fs, sp, look.base, light, t * std::sqrt(a), look.tex, u, *fs.tex);
    add_span(fs, c, sp, z0 <= 0.0);
  }
}

void splat_ellipsoid(const FrameSetup& fs, const Obstacle& o, double cx, double cy, double zc,
                     double rh, double rv, const Look& look) {
  int c0 = 0, c1 = 0;
  if (fs.pre_c0 >= 0) {
    c0 = fs.pre_c0;
    c1 = fs.pre_c1;
  } else if (!column_range(fs, cx, cy, rh, c0, c1)) {
    return;
  }
  const RenderScratch& s = *fs.s;
  const double px = cx - fs.cam_x, py = cy - fs.cam_y;
  const float amb = static_cast<float>(fs.ap->ambient);
  // level of detail: far blobs are computed every 2nd or 3rd column and copied to the
  // neighbours (they are a few hazy pixels wide per column anyway)
  const double dist = std::hypot(px, py) - rh;
  const int lod = dist < 15.0 ? 1 : (dist < 35.0 ? 2 : 3);
  for (int c = c0; c <= c1; c += lod) {
    if (closed(fs, c)) continue;
    const double dx = s.dir_x[static_cast<std::size_t>(c)],
                 dy = s.dir_y[static_cast<std::size_t>(c)];
    const double len = s.dir_len[static_cast<std::size_t>(c)];
    const double ux = dx * s.inv_len[static_cast<std::size_t>(c)],
                 uy = dy * s.inv_len[static_cast<std::size_t>(c)];
    const double e = ux * py - uy * px;  // signed offset of the centre from the ray (left +)
    if (std::abs(e) >= rh) continue;
    const double q = std::sqrt(1.0 - (e * e) / (rh * rh));
    const double sc = ux * px + uy * py;
    const double t_c = sc / len;
    double t_f = (sc - rh * q) / len;
    if (t_c < kNear_m) continue;
    if (t_f < kNear_m) t_f = kNear_m;
    const double v = rv * q;
    Span sp;
    sp.depth_m = static_cast<float>(t_f);
    sp.top = static_cast<float>((fs.cam_z - (zc + v)) * fs.f / t_c);
    if (hidden(fs, c, sp.top, sp.depth_m)) continue;
    const double zb = std::max(0.0, zc - v);
    sp.bot = static_cast<float>((fs.cam_z - zb) * fs.f / t_c);
    sp.id = o.id;
    // normal of the front point, in the plane
    const double nx = (-ux * q * rh + (-uy) * (-e)) / rh, ny = (-uy * q * rh + ux * (-e)) / rh;
    const float diff =
        std::max(0.f, static_cast<float>(nx) * fs.light_x + static_cast<float>(ny) * fs.light_y);
    const float light = amb + (1.f - amb) * (0.9f * diff + 0.4f * fs.light_z);
    const int u = static_cast<int>((e / rh + 1.0) * 0.5 * kTexU * std::max(1.0, rh * 3.0)) +
                  static_cast<int>(o.look >> 20);
    shade(fs, sp, look.base, light, t_f * len, look.tex, u, *fs.tex);
    for (int k = 0; k < lod && c + k <= c1; ++k) add_span(fs, c + k, sp, zb <= 0.0);
  }
}

void splat_branch(const FrameSetup& fs, const Obstacle& o, const Look& look) {
  int c0 = 0, c1 = 0;
  const double mx = 0.5 * (o.x0_m + o.x1_m), my = 0.5 * (o.y0_m + o.y1_m);
  const double half = 0.5 * std::hypot(o.x1_m - o.x0_m, o.y1_m - o.y0_m) + o.radius_m;
  if (fs.pre_c0 >= 0) {
    c0 = fs.pre_c0;
    c1 = fs.pre_c1;
  } else if (!column_range(fs, mx, my, half, c0, c1)) {
    return;
  }
  const RenderScratch& s = *fs.s;
  const double r = o.radius_m;
  const double ax = o.x0_m - fs.cam_x, ay = o.y0_m - fs.cam_y;
  const double bx = o.x1_m - fs.cam_x, by = o.y1_m - fs.cam_y;
  const float amb = static_cast<float>(fs.ap->ambient);
  for (int c = c0; c <= c1; ++c) {
    if (closed(fs, c)) continue;
    const double dx = s.dir_x[static_cast<std::size_t>(c)],
                 dy = s.dir_y[static_cast<std::size_t>(c)];
    const double len = s.dir_len[static_cast<std::size_t>(c)];
    const double ux = dx / len, uy = dy / len;
    const double ea = ux * ay - uy * ax, eb = ux * by - uy * bx;
    double s1 = 0.0, s2 = 1.0;
    if (std::abs(eb - ea) < 1e-12) {
      if (std::abs(ea) > r) continue;
    } else {
      s1 = (-r - ea) / (eb - ea);
      s2 = (r - ea) / (eb - ea);
      if (s1 > s2) std::swap(s1, s2);
      s1 = std::max(0.0, s1);
      s2 = std::min(1.0, s2);
      if (s1 > s2) continue;
    }
    float top = 1e30f, bot = -1e30f, depth = 1e30f;
    bool ok = true;
    for (const double sv : {s1, s2}) {
      const double qx = ax + sv * (bx - ax), qy = ay + sv * (by - ay);
      const double t = (ux * qx + uy * qy) / len;
      if (t < kNear_m) {
        ok = false;
        break;
      }
      const double z = o.z0_m + sv * (o.z1_m - o.z0_m);
      top = std::min(top, static_cast<float>((fs.cam_z - (z + r)) * fs.f / t));
      bot = std::max(bot, static_cast<float>((fs.cam_z - (z - r)) * fs.f / t));
      depth = std::min(depth, static_cast<float>(t));
    }
    if (!ok) continue;
    Span sp;
    sp.depth_m = depth;
    sp.top = top;
    sp.bot = std::max(bot, top + 0.6f);  // thin branches stay at least a fraction of a pixel
    sp.id = o.id;
    const float light = amb + (1.f - amb) * 0.6f;
    const int u = static_cast<int>(s1 * 200.0) + static_cast<int>(o.look >> 20);
    shade(fs, sp, look.base, light, depth * len, look.tex, u, *fs.tex);
    add_span(fs, c, sp, false);
  }
}

void splat_board(const FrameSetup& fs, const Obstacle& o, const Look& look) {
  int c0 = 0, c1 = 0;
  const double half = 0.5 * std::hypot(o.x1_m - o.x0_m, o.y1_m - o.y0_m) + 0.05;
  if (fs.pre_c0 >= 0) {
    c0 = fs.pre_c0;
    c1 = fs.pre_c1;
  } else if (!column_range(fs, o.x_m, o.y_m, half, c0, c1)) {
    return;
  }
  const RenderScratch& s = *fs.s;
  const double ax = o.x0_m - fs.cam_x, ay = o.y0_m - fs.cam_y;
  const double ex = o.x1_m - o.x0_m, ey = o.y1_m - o.y0_m;
  // board normal for lighting
  const double nl = std::hypot(ex, ey);
  const double nx = -ey / nl, ny = ex / nl;
  const float amb = static_cast<float>(fs.ap->ambient);
  const float diff =
      std::abs(static_cast<float>(nx) * fs.light_x + static_cast<float>(ny) * fs.light_y);
  for (int c = c0; c <= c1; ++c) {
    if (closed(fs, c)) continue;
    const double dx = s.dir_x[static_cast<std::size_t>(c)],
                 dy = s.dir_y[static_cast<std::size_t>(c)];
    // solve t d = a + s e
    const double den = dx * ey - dy * ex;
    if (std::abs(den) < 1e-12) continue;
    const double t = (ax * ey - ay * ex) / den;
    const double sv = (ax * dy - ay * dx) / den;
    if (sv < 0.0 || sv > 1.0 || t < kNear_m) continue;
    Span sp;
    sp.depth_m = static_cast<float>(t);
    sp.top = static_cast<float>((fs.cam_z - o.z_max_m) * fs.f / t);
    sp.bot = static_cast<float>((fs.cam_z - o.z_min_m) * fs.f / t);
    sp.id = o.id;
    shade(fs, sp, look.base, amb + (1.f - amb) * diff, t * std::hypot(dx, dy), look.tex,
          static_cast<int>(sv * 63.0), *fs.tex);
    add_span(fs, c, sp, false);
  }
}

void splat(FrameSetup& fs, const Obstacle& o) {
  const Appearance& ap = *fs.ap;
  // bounding circle and top of everything drawn for the obstacle
  double bx = o.x_m, by = o.y_m, rad = o.radius_m, zt = o.z_max_m;
  if (o.kind == ObstacleKind::tree) {
    rad = std::max(rad, o.crown_radius_m);
    if (o.crown_radius_m > 0.0) zt = std::max(zt, o.crown_top_m);
  } else if (o.kind == ObstacleKind::branch) {
    bx = 0.5 * (o.x0_m + o.x1_m);
    by = 0.5 * (o.y0_m + o.y1_m);
    rad = 0.5 * (std::abs(o.x1_m - o.x0_m) + std::abs(o.y1_m - o.y0_m)) + o.radius_m;
  } else if (o.kind == ObstacleKind::sign) {
    rad = 0.5 * (std::abs(o.x1_m - o.x0_m) + std::abs(o.y1_m - o.y0_m)) + 0.05;
  }
  const double df = (bx - fs.cam_x) * fs.fwd_x + (by - fs.cam_y) * fs.fwd_y;
  if (df + rad < kNear_m || df - rad > fs.range_m) return;
  const double dl = (bx - fs.cam_x) * fs.left_x + (by - fs.cam_y) * fs.left_y;
  if (std::abs(dl) - rad * fs.wedge_sec > std::max(df, 0.0) * fs.wedge_tan) return;
  int c0 = 0, c1 = 0;
  if (!column_range(fs, bx, by, rad, c0, c1)) return;
  const double dmin = std::max(df - rad, static_cast<double>(kNear_m));
  fs.obj_depth = static_cast<float>(dmin);
  fs.obj_top = static_cast<float>(zt > fs.cam_z ? (fs.cam_z - zt) * fs.f / dmin
                                                : (fs.cam_z - zt) * fs.f / (df + rad));
  bool any = false;
  for (int c = c0; c <= c1 && !any; ++c) any = !closed(fs, c);
  if (!any) return;
  fs.pre_c0 = c0;
  fs.pre_c1 = c1;
  switch (o.kind) {
    case ObstacleKind::tree: {
      const Look trunk = look_of(o, ap, false);
      fs.pre_c0 = -1;  // the trunk is narrower than the crown: its own range
      splat_cylinder(fs, o, o.x_m, o.y_m, o.radius_m, 0.0, o.z_max_m, trunk);
      fs.pre_c0 = c0;
      fs.pre_c1 = c1;
      if (o.crown_radius_m > 0.0) {
        const Look crown = look_of(o, ap, true);
        splat_ellipsoid(fs, o, o.x_m, o.y_m, 0.5 * (o.crown_base_m + o.crown_top_m),
                        o.crown_radius_m, 0.5 * (o.crown_top_m - o.crown_base_m), crown);
      }
      break;
    }
    case ObstacleKind::pole:
      splat_cylinder(fs, o, o.x_m, o.y_m, o.radius_m, 0.0, o.z_max_m, look_of(o, ap, false));
      break;
    case ObstacleKind::sign: {
      const Look board = look_of(o, ap, false);
      splat_board(fs, o, board);
      fs.pre_c0 = -1;
      Look post = board;
      post.base[0] = post.base[1] = post.base[2] = 110.f;
      post.tex = Renderer::Textures::metal;
      splat_cylinder(fs, o, o.x_m, o.y_m, kSignPostRadius_m, 0.0, o.z_min_m, post);
      break;
    }
    case ObstacleKind::branch:
      splat_branch(fs, o, look_of(o, ap, false));
      break;
    default:
      splat_ellipsoid(fs, o, o.x_m, o.y_m, 0.5 * (o.z_min_m + o.z_max_m), o.radius_m,
                      0.5 * (o.z_max_m - o.z_min_m), look_of(o, ap, false));
  }
  fs.pre_c0 = -1;
}

// ---- the stages of one view (Renderer::render_pinhole runs them in this order) ----

// Stage 1, setup: the level camera's columns, wide enough for the rolled image, each column's ray,
// the view wedge and the haze table; the scratch's per-column arrays sized and cleared.
FrameSetup setup_view(const CameraPose& pose, const PinholeView& pinhole, int height,
                      const WorldParams& wp, const Renderer::Textures& tex, RenderScratch& s) {
  const CameraParams& cam = wp.camera;
  const Appearance& ap = wp.appearance;
  const int W = pinhole.width, H = height;
  FrameSetup fs{};
  fs.tex = &tex;
  fs.ap = &ap;
  fs.s = &s;
  fs.width = W;
  fs.height = H;
  fs.f = pinhole.focal_px;
  fs.cam_x = pose.x_m;
  fs.cam_y = pose.y_m;
  fs.cam_z = pose.z_m;
  fs.fwd_x = std::cos(pose.yaw_rad);
  fs.fwd_y = std::sin(pose.yaw_rad);
  fs.left_x = -fs.fwd_y;
  fs.left_y = fs.fwd_x;
  fs.range_m = cam.max_range_m > 0.0 ? cam.max_range_m : 2.0 * ap.haze_distance_m;
  const double cr = std::cos(pose.roll_rad), sr = std::sin(pose.roll_rad);
  fs.cos_roll = cr;
  fs.sin_roll = sr;
  const double amax = 0.5 * W * std::abs(cr) + 0.5 * H * std::abs(sr) + 2.0;
  fs.bmax = 0.5 * W * std::abs(sr) + 0.5 * H * std::abs(cr) + 2.0;
  fs.A0 = static_cast<int>(std::ceil(amax));
  fs.NC = 2 * fs.A0 + 1;
  fs.light_x = static_cast<float>(std::cos(ap.sun_azimuth_rad) * std::cos(ap.sun_elevation_rad));
  fs.light_y = static_cast<float>(std::sin(ap.sun_azimuth_rad) * std::cos(ap.sun_elevation_rad));
  fs.light_z = static_cast<float>(std::sin(ap.sun_elevation_rad));
  fs.haze_inv = static_cast<float>(1.0 / ap.haze_distance_m);
  const auto NC = static_cast<std::size_t>(fs.NC);
  s.spans.resize(NC * RenderScratch::kMaxSpans);
  s.count.assign(NC, 0);
  s.occ_top.assign(NC, 1e30f);
  s.occ_depth.assign(NC, 0.f);
  s.sky_top.assign(NC, 1e30f);
  s.sky_bot.assign(NC, -1e30f);
  s.sky_depth.assign(NC, 0.f);
  s.dir_x.resize(NC);
  s.dir_y.resize(NC);
  s.sky_u.resize(NC);
  s.dir_len.resize(NC);
  s.inv_len.resize(NC);
  fs.haze_lut_scale = static_cast<float>((kHazeLut - 1) / (2.0 * fs.range_m));
  if (s.haze_key[0] != fs.range_m || s.haze_key[1] != ap.haze_distance_m) {
    s.haze_lut.resize(kHazeLut);
    for (int i = 0; i < kHazeLut; ++i)
      s.haze_lut[static_cast<std::size_t>(i)] =
          haze_of(fs, i / static_cast<double>(fs.haze_lut_scale));
    s.haze_key[0] = fs.range_m;
    s.haze_key[1] = ap.haze_distance_m;
  }
  fs.haze_lut = s.haze_lut.data();
  for (int c = 0; c < fs.NC; ++c) {
    const double ac = c - fs.A0 + 0.5;
    const double k = -ac / fs.f;
    s.dir_x[static_cast<std::size_t>(c)] = fs.fwd_x + k * fs.left_x;
    s.dir_y[static_cast<std::size_t>(c)] = fs.fwd_y + k * fs.left_y;
    s.dir_len[static_cast<std::size_t>(c)] = std::sqrt(1.0 + k * k);
    s.inv_len[static_cast<std::size_t>(c)] = 1.0 / std::sqrt(1.0 + k * k);
    const double az = pose.yaw_rad + std::atan(k);
    s.sky_u[static_cast<std::size_t>(c)] =
        static_cast<int>(std::floor(az / (2.0 * kPi) * 512.0 * 2.0)) & 511;
  }
  const double half_tan = amax / fs.f;
  fs.wedge_tan = half_tan;
  fs.wedge_sec = std::sqrt(1.0 + half_tan * half_tan);
  return fs;
}

// The ground the view can see: around the wedge's triangle out to the draw distance, 1 m wider.
Rect view_area(const FrameSetup& fs) {
  const double far_l = fs.range_m * fs.wedge_tan;
  const double px[3] = {fs.cam_x, fs.cam_x + fs.range_m * fs.fwd_x + far_l * fs.left_x,
                        fs.cam_x + fs.range_m * fs.fwd_x - far_l * fs.left_x};
  const double py[3] = {fs.cam_y, fs.cam_y + fs.range_m * fs.fwd_y + far_l * fs.left_y,
                        fs.cam_y + fs.range_m * fs.fwd_y - far_l * fs.left_y};
  return {*std::min_element(px, px + 3) - 1.0, *std::max_element(px, px + 3) + 1.0,
          *std::min_element(py, py + 3) - 1.0, *std::max_element(py, py + 3) + 1.0};
}

// The forest's procedural tiles in view, nearest first, their obstacles splatted; a tile whose
// every column is already closed for its nearest point and the tallest obstacle (`max_top_m`) is
// skipped whole (most of the far forest in dense worlds).
void splat_tiles(FrameSetup& fs, const World& world, double max_top_m) {
  const Rect view = view_area(fs);
  const double t = world.params().tile_size_m, m = world.max_reach_m();
  const auto tx0 = static_cast<std::int64_t>(std::floor((view.xmin - m) / t));
  const auto tx1 = static_cast<std::int64_t>(std::floor((view.xmax + m) / t));
  const auto ty0 = static_cast<std::int64_t>(std::floor((view.ymin - m) / t));
  const auto ty1 = static_cast<std::int64_t>(std::floor((view.ymax + m) / t));
  struct TileRef {
    double d2;
    std::int64_t tx, ty;
  };
  thread_local std::vector<TileRef> order;
  order.clear();
  for (std::int64_t tx = tx0; tx <= tx1; ++tx) {
    for (std::int64_t ty = ty0; ty <= ty1; ++ty) {
      const double mx = (static_cast<double>(tx) + 0.5) * t - fs.cam_x;
      const double my = (static_cast<double>(ty) + 0.5) * t - fs.cam_y;
      // skip tiles entirely behind the camera
      const double df = mx * fs.fwd_x + my * fs.fwd_y;
      if (df < -(0.75 * t + m)) continue;
      order.push_back({mx * mx + my * my, tx, ty});
    }
  }
  std::sort(order.begin(), order.end(), [](const TileRef& a, const TileRef& b) {
    return a.d2 < b.d2 || (a.d2 == b.d2 && (a.tx < b.tx || (a.tx == b.tx && a.ty < b.ty)));
  });
  const double tile_rad = 0.7072 * t + m;
  for (const auto& tr : order) {
    const double tcx = (static_cast<double>(tr.tx) + 0.5) * t;
    const double tcy = (static_cast<double>(tr.ty) + 0.5) * t;
    int c0 = 0, c1 = 0;
    if (!column_range(fs, tcx, tcy, tile_rad, c0, c1)) continue;
    const double df = (tcx - fs.cam_x) * fs.fwd_x + (tcy - fs.cam_y) * fs.fwd_y;
    const double dmin = std::max(df - tile_rad, static_cast<double>(kNear_m));
    fs.obj_depth = static_cast<float>(dmin);
    fs.obj_top = static_cast<float>((fs.cam_z - max_top_m) * fs.f / dmin);
    bool any = false;
    for (int c = c0; c <= c1 && !any; ++c) any = !closed(fs, c);
    if (!any) continue;
    for (const auto& o : fs.s->tiles.tile(world, tr.tx, tr.ty)) splat(fs, o);
  }
}

// Indoors: the camouflage wall behind everything, in every column not yet closed.
void splat_backdrop(FrameSetup& fs) {
  const Appearance& ap = *fs.ap;
  if (!ap.indoor || !(ap.backdrop_radius_m > 0.0)) return;
  const RenderScratch& s = *fs.s;
  fs.obj_top = -1e30f;
  fs.obj_depth = 1e30f;
  const double ox = fs.cam_x - ap.backdrop_x_m, oy = fs.cam_y - ap.backdrop_y_m;
  const double rr = ap.backdrop_radius_m;
  const float camo[3] = {ap.leaves[0] * 0.9f, ap.leaves[1] * 0.9f, ap.leaves[2] * 0.9f};
  for (int c = 0; c < fs.NC; ++c) {
    if (closed(fs, c)) continue;
    const double dx = s.dir_x[static_cast<std::size_t>(c)],
                 dy = s.dir_y[static_cast<std::size_t>(c)];
    const double a = dx * dx + dy * dy, b = dx * ox + dy * oy, cc = ox * ox + oy * oy - rr * rr;
    const double disc = b * b - a * cc;
    if (disc < 0.0) continue;
    const double t = (-b + std::sqrt(disc)) / a;
    if (t < kNear_m) continue;
    Span sp;
    sp.depth_m = static_cast<float>(t);
    sp.top = static_cast<float>((fs.cam_z - ap.backdrop_height_m) * fs.f / t);
    sp.bot = static_cast<float>(fs.cam_z * fs.f / t);
    sp.id = 0;
    const double ang = fast_atan2(oy + t * dy, ox + t * dx);
    const int u = static_cast<int>((ang / (2.0 * kPi) + 0.5) * kTexU * 8);
    shade(fs, sp, camo, static_cast<float>(ap.ambient + 0.3), t * std::sqrt(a),
          Renderer::Textures::camo, u, *fs.tex);
    add_span(fs, c, sp, true);
  }
}

// Stage 2, columns: every obstacle near the view wedge into the spans of the columns it touches,
// front to back: the world's own obstacles, the scenario's, the forest's tiles, then the wall.
void splat_scene(FrameSetup& fs, const World& world, int scenario, double max_top_m) {
  for (const auto& o : world.explicit_obstacles()) splat(fs, o);
  if (scenario >= 0)
    for (const auto& o : world.scenario(scenario).obstacles) splat(fs, o);
  if (!world.params().populations.empty()) splat_tiles(fs, world, max_top_m);
  splat_backdrop(fs);
}

// Per-row tables of the level image (row r is at b' = r - R0 + 0.5): the depth of the ground below
// the horizon or of the canopy above it, its haze, and the sky's elevation index; the level image
// sized for the buffers asked for.
void prepare_level_rows(FrameSetup& fs, bool want_depth, bool want_ids) {
  RenderScratch& s = *fs.s;
  const Appearance& ap = *fs.ap;
  const float f = static_cast<float>(fs.f);
  const float zf = static_cast<float>(fs.cam_z * fs.f);
  const auto range = static_cast<float>(fs.range_m);
  fs.R0 = static_cast<int>(std::ceil(fs.bmax));
  fs.NR = 2 * fs.R0;
  const int R0 = fs.R0, NR = fs.NR;
  const auto NC = static_cast<std::size_t>(fs.NC);
  const auto NRs = static_cast<std::size_t>(NR);
  s.level_bgr.resize(NC * NRs * 3);
  if (want_depth) s.level_depth.resize(NC * NRs);
  if (want_ids) s.level_id.resize(NC * NRs);
  s.owner.resize(NRs);
  s.row_d.resize(NRs);
  s.row_h.resize(NRs);
  s.row_e.resize(NRs);
  const float canopy_dz = static_cast<float>(ap.canopy_height_m - fs.cam_z);
  const float elev_scale = 255.f / (0.5f * static_cast<float>(kPi));
  for (int r = 0; r < NR; ++r) {
    const float bpr = static_cast<float>(r - R0) + 0.5f;
    const auto ri = static_cast<std::size_t>(r);
    if (bpr > 0.f) {
      const float d = zf / bpr;
      s.row_d[ri] = d;
      s.row_h[ri] = d < range ? haze_of(fs, d) : 1.f;
      s.row_e[ri] = 0;
    } else {
      const float d = canopy_dz * f / std::max(-bpr, 1e-3f);
      s.row_d[ri] = d;
      s.row_h[ri] = d < range ? haze_of(fs, d) : 1.f;
      s.row_e[ri] = std::min(255, static_cast<int>(std::atan(-bpr / f) * elev_scale));
    }
  }
}

// What the ground, the sky and the canopy of the level image need, computed once per view.
struct Backdrop {
  float ground_lut[256][3];  // lit ground colour per texel value, by ground patch texel
  float sky_lut[256][3];     // sky colour by elevation index
  bool canopy_on;            // a canopy above (texels below its threshold are leaves)
  float canopy_light, canopy_thr;
  // camera position in ground texels (1/16 m), split into integer (mod 2^16) and fraction
  int gxo, gyo;
  float gxf, gyf;
  // the arena's goal marker (drawn on the floor, not an obstacle), relative to the camera (m)
  bool has_goal;
  float goal_dx, goal_dy;
};

Backdrop make_backdrop(const FrameSetup& fs, const World& world, int scenario) {
  const WorldParams& wp = world.params();
  const Appearance& ap = *fs.ap;
  const Renderer::Textures& tex = *fs.tex;
  Backdrop bd;
  bd.canopy_on = tex.canopy_threshold > 0;
  const float ground_light =
      static_cast<float>(ap.ambient + (1.0 - ap.ambient) * 0.8 * std::sin(ap.sun_elevation_rad));
  for (int v = 0; v < 256; ++v)
    for (int k = 0; k < 3; ++k)
      bd.ground_lut[v][k] =
          (ap.ground_a[k] + (ap.ground_b[k] - ap.ground_a[k]) * static_cast<float>(v) / 255.f) *
          ground_light / 128.f;
  for (int e = 0; e < 256; ++e) {
    const float t = std::sqrt(static_cast<float>(e) / 255.f);
    for (int k = 0; k < 3; ++k)
      bd.sky_lut[e][k] = ap.sky_horizon[k] + (ap.sky_zenith[k] - ap.sky_horizon[k]) * t;
  }
  bd.canopy_light = static_cast<float>(ap.ambient * 0.9);
  bd.canopy_thr = static_cast<float>(tex.canopy_threshold);
  const double gxs = fs.cam_x * 16.0, gys = fs.cam_y * 16.0;
  const auto gxi = static_cast<std::int64_t>(std::floor(gxs));
  const auto gyi = static_cast<std::int64_t>(std::floor(gys));
  bd.gxf = static_cast<float>(gxs - static_cast<double>(gxi));
  bd.gyf = static_cast<float>(gys - static_cast<double>(gyi));
  bd.gxo = static_cast<int>(gxi & 0xffff);
  bd.gyo = static_cast<int>(gyi & 0xffff);
  bd.has_goal = wp.arena && scenario >= 0;
  bd.goal_dx = bd.has_goal ? static_cast<float>(world.scenario(scenario).goal_x_m - fs.cam_x) : 0.f;
  bd.goal_dy = bd.has_goal ? static_cast<float>(world.scenario(scenario).goal_y_m - fs.cam_y) : 0.f;
  return bd;
}

// Rows [lo, hi) of level column c that the rolled image samples (all rows without roll); false
// when there are none.
bool sampled_rows(const FrameSetup& fs, int c, int& lo, int& hi) {
  const double cr = fs.cos_roll, sr = fs.sin_roll;
  const double hw = 0.5 * fs.width, hh = 0.5 * fs.height;
  lo = 0;
  hi = fs.NR;
  if (std::abs(sr) > 1e-9) {
    const double ac = c - fs.A0 + 0.5;
    double b0 = (-hw - ac * cr) / sr, b1 = (hw - ac * cr) / sr;
    if (b0 > b1) std::swap(b0, b1);
    const double b2 = (-hh + ac * sr) / cr, b3 = (hh + ac * sr) / cr;
    const double blo = std::max(b0, std::min(b2, b3)), bhi = std::min(b1, std::max(b2, b3));
    if (blo > bhi) return false;
    lo = std::clamp(static_cast<int>(std::floor(blo)) + fs.R0 - 2, 0, fs.NR);
    hi = std::clamp(static_cast<int>(std::ceil(bhi)) + fs.R0 + 2, 0, fs.NR);
  }
  return lo < hi;
}

// The nearest span of column c covering each row of [lo, hi), into s.owner (0xFF = none): spans
// are painted back to front, a span thinner than a row kept one row thick.
void assign_row_owners(const FrameSetup& fs, int c, int lo, int hi) {
  const RenderScratch& s = *fs.s;
  const auto cs = static_cast<std::size_t>(c);
  const Span* col = &s.spans[cs * RenderScratch::kMaxSpans];
  std::uint8_t* owner = fs.s->owner.data();
  const auto R0 = static_cast<float>(fs.R0);
  std::memset(owner + lo, 0xFF, static_cast<std::size_t>(hi - lo));
  for (int k = s.count[cs] - 1; k >= 0; --k) {
    const Span& sp = col[k];
    int r0 = static_cast<int>(std::ceil(sp.top + R0 - 0.5f));
    int r1 = static_cast<int>(std::ceil(sp.bot + R0 - 0.5f));
    if (r1 <= r0) {  // thinner than a row: keep it one row thick
      r0 = static_cast<int>(std::floor(0.5f * (sp.top + sp.bot) + R0));
      r1 = r0 + 1;
    }
    r0 = std::max(r0, lo);
    r1 = std::min(r1, hi);
    if (r1 > r0) std::memset(owner + r0, k, static_cast<std::size_t>(r1 - r0));
  }
}

// Level column c, each row from the nearest span that covers it, else from the sky or canopy above
// the horizon (rows < R0) and the ground below it; runs of rows with the same owner, each shaded by
// a tight loop. Inlined into shade_level_image's loop over the columns, so that what the columns
// share stays in registers (a call per column costs about 1% of a frame).
[[gnu::always_inline]] inline void shade_level_column(const FrameSetup& fs, const Backdrop& bd,
                                                      int c, bool want_depth, bool want_ids) {
  int lo = 0, hi = 0;
  if (!sampled_rows(fs, c, lo, hi)) return;
  assign_row_owners(fs, c, lo, hi);
  RenderScratch& s = *fs.s;
  const Appearance& ap = *fs.ap;
  const Renderer::Textures& tex = *fs.tex;
  const auto NC = static_cast<std::size_t>(fs.NC);
  const int R0 = fs.R0;
  const auto range = static_cast<float>(fs.range_m);
  const std::uint8_t* ground_fine = tex.ground_fine.data();
  const std::uint8_t* ground_blur = tex.ground_blur.data();
  const std::uint8_t* patch = tex.ground_patch.data();
  const std::uint8_t* canopy = tex.canopy.data();
  const std::uint8_t* clouds = tex.clouds.data();
  const float* row_d = s.row_d.data();
  const float* row_h = s.row_h.data();
  const int* row_e = s.row_e.data();
  const std::uint8_t* owner = s.owner.data();
  constexpr float kInfDepth = std::numeric_limits<float>::infinity();
  constexpr float kGoalRadius2 = 0.35f * 0.35f;
  const float cloud_col[3] = {245.f, 245.f, 245.f};
  const bool canopy_on = bd.canopy_on, has_goal = bd.has_goal;
  const float canopy_light = bd.canopy_light, canopy_thr = bd.canopy_thr;
  const int gxo = bd.gxo, gyo = bd.gyo;
  const float gxf = bd.gxf, gyf = bd.gyf, goal_dx = bd.goal_dx, goal_dy = bd.goal_dy;
  const auto cs = static_cast<std::size_t>(c);
  const Span* col = &s.spans[cs * RenderScratch::kMaxSpans];
  const auto dxw = static_cast<float>(s.dir_x[cs]), dyw = static_cast<float>(s.dir_y[cs]);
  const float dx16 = static_cast<float>(s.dir_x[cs]) * 16.f;
  const float dy16 = static_cast<float>(s.dir_y[cs]) * 16.f;
  const int su = s.sky_u[cs];
  // the level image is row-major: a column's pixels are NC apart, but the ~NR cache lines a
  // column touches stay in L1 for the next columns, and the rotation below reads rows
  std::uint8_t* L = s.level_bgr.data() + cs * 3;
  float* LD = want_depth ? s.level_depth.data() + cs : nullptr;
  std::int32_t* LI = want_ids ? s.level_id.data() + cs : nullptr;
  const auto put = [&](int r, float c0v, float c1v, float c2v, float depth, std::int32_t id) {
    const std::size_t li = static_cast<std::size_t>(r) * NC;
    L[li * 3 + 0] = static_cast<std::uint8_t>(std::min(c0v, 255.f) + 0.5f);
    L[li * 3 + 1] = static_cast<std::uint8_t>(std::min(c1v, 255.f) + 0.5f);
    L[li * 3 + 2] = static_cast<std::uint8_t>(std::min(c2v, 255.f) + 0.5f);
    if (LD) LD[li] = depth;
    if (LI) LI[li] = id;
  };
  int r = lo;
  while (r < hi) {
    const std::uint8_t o = owner[r];
    int e = r + 1;
    while (e < hi && owner[e] == o) ++e;
    if (o != 0xFF) {
      const Span& sp = col[o];
      float v = sp.v0 + (static_cast<float>(r - R0) + 0.5f) * sp.dv;
      for (; r < e; ++r, v += sp.dv) {
        const float tv = sp.tex[static_cast<int>(v) & (kTexV - 1)];
        put(r, sp.a[0] * tv + sp.b[0], sp.a[1] * tv + sp.b[1], sp.a[2] * tv + sp.b[2], sp.depth_m,
            sp.id);
      }
      continue;
    }
    // sky or canopy above the horizon (rows < R0)
    for (; r < e && r < R0; ++r) {
      const auto ri = static_cast<std::size_t>(r);
      const float d = row_d[ri];
      if (canopy_on && d < range) {
        const int ix = (gxo + static_cast<int>(gxf + d * dx16 + 65536.f) - 65536) >> 2;
        const int iy = (gyo + static_cast<int>(gyf + d * dy16 + 65536.f) - 65536) >> 2;
        const std::uint8_t cv = canopy[(ix & (kCanopy - 1)) + (iy & (kCanopy - 1)) * kCanopy];
        if (cv < tex.canopy_threshold) {
          const float h = row_h[ri];
          const float l =
              canopy_light * (0.55f + 1.2f * static_cast<float>(cv) / canopy_thr) * (1.f - h);
          put(r, ap.canopy[0] * l + ap.haze[0] * h, ap.canopy[1] * l + ap.haze[1] * h,
              ap.canopy[2] * l + ap.haze[2] * h, d, 0);
          continue;
        }
      }
      const int el = row_e[ri];
      const float cl = clouds[su + ((el >> 1) & 127) * 512] * (1.f / 255.f);
      put(r, bd.sky_lut[el][0] + (cloud_col[0] - bd.sky_lut[el][0]) * cl,
          bd.sky_lut[el][1] + (cloud_col[1] - bd.sky_lut[el][1]) * cl,
          bd.sky_lut[el][2] + (cloud_col[2] - bd.sky_lut[el][2]) * cl, kInfDepth, 0);
    }
    // ground below it
    for (; r < e; ++r) {
      const auto ri = static_cast<std::size_t>(r);
      const float d = row_d[ri];
      const float h = row_h[ri];
      if (d >= range) {
        put(r, ap.haze[0], ap.haze[1], ap.haze[2], d, 0);
        continue;
      }
      const int ix = gxo + static_cast<int>(gxf + d * dx16 + 65536.f) - 65536;
      const int iy = gyo + static_cast<int>(gyf + d * dy16 + 65536.f) - 65536;
      const float tv =
          (d < 9.f ? ground_fine
                   : ground_blur)[(ix & (kGround - 1)) + (iy & (kGround - 1)) * kGround];
      const std::uint8_t pv =
          patch[((ix >> 3) & (kPatch - 1)) + ((iy >> 3) & (kPatch - 1)) * kPatch];
      const float g = tv * (1.f - h);
      if (has_goal) {
        // the arena goal: a red disc on the floor
        const float ex = d * dxw - goal_dx, ey = d * dyw - goal_dy;
        if (ex * ex + ey * ey < kGoalRadius2) {
          put(r, 40.f * g / 128.f + ap.haze[0] * h, 40.f * g / 128.f + ap.haze[1] * h,
              210.f * g / 128.f + ap.haze[2] * h, d, 0);
          continue;
        }
      }
      put(r, bd.ground_lut[pv][0] * g + ap.haze[0] * h, bd.ground_lut[pv][1] * g + ap.haze[1] * h,
          bd.ground_lut[pv][2] * g + ap.haze[2] * h, d, 0);
    }
  }
}

// Stage 3, level image: every column, with the ground, sky and canopy of this view.
void shade_level_image(const FrameSetup& fs, const World& world, int scenario, bool want_depth,
                       bool want_ids) {
  const Backdrop backdrop = make_backdrop(fs, world, scenario);
  for (int c = 0; c < fs.NC; ++c) shade_level_column(fs, backdrop, c, want_depth, want_ids);
}

// Stage 4, pixels: each pixel of the rolled camera image takes the nearest level pixel (16.16
// fixed point); without roll a camera row is a level row, shifted.
void rotate_into_camera(const FrameSetup& fs, cv::Mat& frame, cv::Mat* depth_out,
                        cv::Mat* ids_out) {
  const RenderScratch& s = *fs.s;
  const int W = fs.width, H = fs.height, NR = fs.NR, R0 = fs.R0;
  const auto NC = static_cast<std::size_t>(fs.NC);
  const double cr = fs.cos_roll, sr = fs.sin_roll;
  const std::uint8_t* level = s.level_bgr.data();
  constexpr double kOne = 65536.0;
  const auto step_a = static_cast<std::int64_t>(std::llround(cr * kOne));
  const auto step_b = static_cast<std::int64_t>(std::llround(sr * kOne));
  for (int j = 0; j < H; ++j) {
    const double b = j + 0.5 - 0.5 * H, a0 = 0.5 - 0.5 * W;
    auto ax = static_cast<std::int64_t>(std::floor((a0 * cr - b * sr + fs.A0) * kOne));
    auto bx = static_cast<std::int64_t>(std::floor((a0 * sr + b * cr + R0) * kOne));
    std::uint8_t* out = frame.ptr<std::uint8_t>(j);
    float* dout = depth_out ? depth_out->ptr<float>(j) : nullptr;
    std::int32_t* iout = ids_out ? ids_out->ptr<std::int32_t>(j) : nullptr;
    if (step_b == 0 && step_a == 65536) {
      // no roll: a row of the level image, shifted
      const auto r = static_cast<std::size_t>(std::clamp(static_cast<int>(bx >> 16), 0, NR - 1));
      const std::size_t li = r * NC + static_cast<std::size_t>(ax >> 16);
      std::memcpy(out, level + li * 3, static_cast<std::size_t>(W) * 3);
      if (dout) std::memcpy(dout, s.level_depth.data() + li, static_cast<std::size_t>(W) * 4);
      if (iout) std::memcpy(iout, s.level_id.data() + li, static_cast<std::size_t>(W) * 4);
      continue;
    }
    // runs of pixels that read one level row with consecutive columns are copied at once
    int i = 0;
    while (i < W) {
      const std::int64_t rr = bx >> 16;
      int n = W - i;
      if (step_b > 0) {
        n = std::min<std::int64_t>(n, (((rr + 1) << 16) - bx + step_b - 1) / step_b);
      } else if (step_b < 0) {
        n = std::min<std::int64_t>(n, (bx - (rr << 16)) / (-step_b) + 1);
      }
      n = std::max(n, 1);
      const auto c_first = static_cast<std::size_t>(ax >> 16);
      const auto c_last = static_cast<std::size_t>((ax + step_a * (n - 1)) >> 16);
      const auto r = static_cast<std::size_t>(std::clamp(static_cast<int>(rr), 0, NR - 1));
      if (c_last - c_first == static_cast<std::size_t>(n - 1)) {
        const std::size_t li = r * NC + c_first;
        std::memcpy(out + 3 * i, level + li * 3, static_cast<std::size_t>(n) * 3);
        if (dout) std::memcpy(dout + i, s.level_depth.data() + li, static_cast<std::size_t>(n) * 4);
        if (iout) std::memcpy(iout + i, s.level_id.data() + li, static_cast<std::size_t>(n) * 4);
        ax += step_a * n;
        bx += step_b * n;
        i += n;
        continue;
      }
      for (int k = 0; k < n; ++k, ++i, ax += step_a, bx += step_b) {
        const std::size_t li = r * NC + static_cast<std::size_t>(ax >> 16);
        const std::uint8_t* src = level + li * 3;
        out[3 * i + 0] = src[0];
        out[3 * i + 1] = src[1];
        out[3 * i + 2] = src[2];
        if (dout) dout[i] = s.level_depth[li];
        if (iout) iout[i] = s.level_id[li];
      }
    }
  }
}

}  // namespace

void Renderer::render(const CameraPose& pose, int scenario, std::uint64_t noise_index,
                      RenderScratch& s, cv::Mat& frame, const RenderBuffers& buffers) const {
  const CameraParams& cam = world_->params().camera;
  const int W = cam.width, H = cam.height;
  frame.create(H, W, CV_8UC3);
  if (buffers.depth_m) buffers.depth_m->create(H, W, CV_32FC1);
  if (buffers.ids) buffers.ids->create(H, W, CV_32SC1);
  camera_views(cam, s.views);
  for (const PinholeView& view : s.views) {
    // each virtual camera's strip of the frame; the body's roll is a rotation about the forward
    // axis, which a camera turned by yaw_offset sees as roll * cos(yaw_offset) (and a pitch,
    // which this renderer leaves out: docs/beyond.md)
    const cv::Rect strip(view.x0, 0, view.width, H);
    cv::Mat part = frame(strip);
    cv::Mat depth_part, ids_part;
    if (buffers.depth_m) depth_part = (*buffers.depth_m)(strip);
    if (buffers.ids) ids_part = (*buffers.ids)(strip);
    CameraPose turned = pose;
    turned.yaw_rad += view.yaw_offset_rad;
    turned.roll_rad *= std::cos(view.yaw_offset_rad);
    render_pinhole(turned, view, scenario, s, part, buffers.depth_m ? &depth_part : nullptr,
                   buffers.ids ? &ids_part : nullptr);
  }
  add_sensor_effects(noise_index, frame);
}

void Renderer::render_pinhole(const CameraPose& pose, const PinholeView& pinhole, int scenario,
                              RenderScratch& s, cv::Mat& frame, cv::Mat* depth_out,
                              cv::Mat* ids_out) const {
  const bool want_depth = depth_out != nullptr, want_ids = ids_out != nullptr;
  // 1. setup: level columns wide enough for the rolled image, and their rays
  FrameSetup fs = setup_view(pose, pinhole, frame.rows, world_->params(), *tex_, s);
  // 2. columns: obstacles front to back, as spans of rows per column
  splat_scene(fs, *world_, scenario, max_top_m_);
  // 3. level image, column by column: nearest span per row, else ground or sky
  prepare_level_rows(fs, want_depth, want_ids);
  shade_level_image(fs, *world_, scenario, want_depth, want_ids);
  // 4. pixels: the level image rotated by the roll into the camera image
  rotate_into_camera(fs, frame, depth_out, ids_out);
}

void Renderer::add_sensor_effects(std::uint64_t noise_index, cv::Mat& frame) const {
  const World& world = *world_;
  const CameraParams& cam = world.params().camera;
  const Textures& tex = *tex_;
  // sensor noise: saturating add and subtract of shifted noise planes (SIMD in OpenCV)
  if (!tex.noise_pos.empty()) {
    const std::uint64_t ns = derive_seed(world.seed(), "render/noise", noise_index);
    const int ox = static_cast<int>(ns % 61) * 3, oy = static_cast<int>((ns >> 8) % 61);
    cv::Mat flat = frame.reshape(1);
    const cv::Rect roi(ox, oy, flat.cols, flat.rows);
    cv::add(flat, tex.noise_pos(roi), flat);
    cv::subtract(flat, tex.noise_neg(roi), flat);
  }
  if (cam.jpeg_quality > 0) {
    std::vector<std::uint8_t> buf;
    cv::imencode(".jpg", frame, buf, {cv::IMWRITE_JPEG_QUALITY, cam.jpeg_quality});
    cv::imdecode(buf, cv::IMREAD_COLOR, &frame);
  }
}

}  // namespace forestpilot::sim
