// Tests src/forestpilot/sim/renderer.cpp.
#include "forestpilot/sim/renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

WorldParams test_params(int w, int h, double hfov_deg) {
  WorldParams p;
  p.name = "test";
  p.camera.width = w;
  p.camera.height = h;
  p.camera.hfov_deg = hfov_deg;
  p.appearance = make_appearance("park", 1);
  return p;
}

Obstacle tree(double x, double y, double r, double h = 12.0) {
  Obstacle o;
  o.kind = ObstacleKind::tree;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_max_m = h;
  return o;
}

struct Shot {
  cv::Mat frame, depth, ids;
};

Shot shoot(const World& w, const CameraPose& pose, std::uint64_t noise = 0) {
  const Renderer r(w);
  RenderScratch s;
  Shot out;
  r.render(pose, -1, noise, s, out.frame, {&out.depth, &out.ids});
  return out;
}

// Columns of `row` whose id is `id`: first, last, count.
struct IdRun {
  int first = -1, last = -1, count = 0;
  double centre() const { return 0.5 * (first + last); }
};
IdRun run_of(const cv::Mat& ids, int row, std::int32_t id) {
  IdRun r;
  for (int c = 0; c < ids.cols; ++c) {
    if (ids.at<std::int32_t>(row, c) != id) continue;
    if (r.first < 0) r.first = c;
    r.last = c;
    ++r.count;
  }
  return r;
}

// Image column (pixel index, centres at i + 0.5) where a ray at `slope` = left / forward lands.
double column_of_slope(double slope, int width, double f) {
  return 0.5 * width - f * slope - 0.5;
}

TEST(Renderer, SingleTreeAtPredictedColumnAndWidth) {
  const WorldParams p = test_params(320, 240, 93.0);
  const World w(p, {tree(5.0, 1.0, 0.3)}, {}, 1);
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, 0.0});
  const std::int32_t id = w.explicit_obstacles()[0].id;
  const double f = p.camera.focal_px();
  const double d = std::hypot(5.0, 1.0), theta = std::atan2(1.0, 5.0), alpha = std::asin(0.3 / d);
  const double left = column_of_slope(std::tan(theta + alpha), 320, f);
  const double right = column_of_slope(std::tan(theta - alpha), 320, f);
  const IdRun r = run_of(s.ids, 120, id);
  ASSERT_GT(r.count, 0);
  EXPECT_NEAR(r.centre(), 0.5 * (left + right), 0.75);
  EXPECT_NEAR(r.count, right - left, 1.01);
  EXPECT_EQ(r.count, r.last - r.first + 1);  // one solid run
  // the tree stands on the ground: its base row is where the ground at its depth is
  int base = -1;
  const int c = static_cast<int>(std::lround(r.centre()));
  for (int row = 0; row < 240; ++row)
    if (s.ids.at<std::int32_t>(row, c) == id) base = row;
  const double depth = s.depth.at<float>(120, c);
  EXPECT_NEAR(base, 120 + 1.5 * f / depth - 0.5, 1.0);
}

TEST(Renderer, DepthBufferIsTheForwardDepthOfTheSurface) {
  const WorldParams p = test_params(320, 240, 93.0);
  const World w(p, {tree(6.0, 0.0, 0.25)}, {}, 1);
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, 0.0});
  // centre column 160 looks along slope k = -(160.5 - 160)/f
  const double f = p.camera.focal_px();
  const double k = -0.5 / f;
  // (t - 6)^2 + (k t)^2 = 0.25^2, nearer root
  const double a = 1 + k * k, b = -12.0, cc = 36.0 - 0.0625;
  const double t = (-b - std::sqrt(b * b - 4 * a * cc)) / (2 * a);
  EXPECT_NEAR(s.depth.at<float>(100, 160), t, 1e-3);
  // ground below: forward depth = altitude * f / row offset
  const int row = 230;
  const double g = 1.5 * f / (row + 0.5 - 120.0);
  EXPECT_NEAR(s.depth.at<float>(row, 10), g, 1e-3 * g);
  EXPECT_EQ(s.ids.at<std::int32_t>(row, 10), 0);
  EXPECT_TRUE(std::isinf(s.depth.at<float>(0, 10)));  // sky
}

class Fov : public ::testing::TestWithParam<double> {};

TEST_P(Fov, HorizontalFieldOfViewIsWhatWasAskedFor) {
  const double hfov = GetParam();
  const WorldParams p = test_params(320, 240, hfov);
  const double half = 0.5 * hfov * kPi / 180.0, margin = 3.0 * kPi / 180.0;
  std::vector<Obstacle> poles;
  for (const double az : {half - margin, -(half - margin), half + margin, -(half + margin)})
    poles.push_back(tree(10.0 * std::cos(az), 10.0 * std::sin(az), 0.05));
  const World w(p, poles, {}, 1);
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, 0.0});
  const double f = 160.0 / std::tan(half);  // the pinhole for this field of view
  const auto& o = w.explicit_obstacles();
  const IdRun in_left = run_of(s.ids, 120, o[0].id), in_right = run_of(s.ids, 120, o[1].id);
  ASSERT_GT(in_left.count, 0);
  ASSERT_GT(in_right.count, 0);
  EXPECT_NEAR(in_left.centre(), column_of_slope(std::tan(half - margin), 320, f), 1.0);
  EXPECT_NEAR(in_right.centre(), column_of_slope(-std::tan(half - margin), 320, f), 1.0);
  EXPECT_LT(in_left.centre(), 30.0);
  EXPECT_GT(in_right.centre(), 290.0);
  EXPECT_EQ(run_of(s.ids, 120, o[2].id).count, 0);  // just outside the field of view
  EXPECT_EQ(run_of(s.ids, 120, o[3].id).count, 0);
}

INSTANTIATE_TEST_SUITE_P(Angles, Fov, ::testing::Values(93.0, 60.0, 120.0));

TEST(CameraViews, OneViewIsThePinholeAndSeveralTileTheFrame) {
  CameraParams c;
  c.width = 640;
  c.hfov_deg = 93.0;
  const auto one = camera_views(c);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].x0, 0);
  EXPECT_EQ(one[0].width, 640);
  EXPECT_EQ(one[0].focal_px, c.focal_px());  // bit for bit: the paper's frames do not change
  EXPECT_EQ(one[0].yaw_offset_rad, 0.0);

  c.hfov_deg = 150.0;
  c.views = 3;
  const auto three = camera_views(c);
  ASSERT_EQ(three.size(), 3u);
  int x = 0;
  double left_edge = 0.5 * 150.0 * kPi / 180.0;  // the frame's left edge looks this far left
  for (const auto& v : three) {
    EXPECT_EQ(v.x0, x);  // contiguous strips
    x += v.width;
    // each strip's left edge looks where the previous one's right edge did
    const double half = std::atan(0.5 * v.width / v.focal_px);
    EXPECT_NEAR(v.yaw_offset_rad + half, left_edge, 1e-12);
    left_edge = v.yaw_offset_rad - half;
  }
  EXPECT_EQ(x, 640);
  EXPECT_NEAR(left_edge, -0.5 * 150.0 * kPi / 180.0, 1e-12);
  EXPECT_NEAR(three[0].yaw_offset_rad, -three[2].yaw_offset_rad, 1e-12);  // symmetric
  EXPECT_NEAR(three[1].yaw_offset_rad, 0.0, 1e-3);
}

TEST(Renderer, WideCameraSeesEachPoleWhereItsViewPutsIt) {
  WorldParams p = test_params(480, 160, 150.0);
  p.camera.views = 3;
  const double half = 0.5 * 150.0 * kPi / 180.0, margin = 3.0 * kPi / 180.0;
  // poles inside the field of view (also across the views' seams) and just outside it
  const std::vector<double> inside = {half - margin, 0.75, 0.45, 0.0, -0.3, -0.8, -(half - margin)};
  std::vector<Obstacle> poles;
  for (const double az : inside)
    poles.push_back(tree(10.0 * std::cos(az), 10.0 * std::sin(az), 0.05));
  poles.push_back(tree(10.0 * std::cos(half + margin), 10.0 * std::sin(half + margin), 0.05));
  poles.push_back(tree(10.0 * std::cos(half + margin), -10.0 * std::sin(half + margin), 0.05));
  const World w(p, poles, {}, 1);
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, 0.0});
  const auto views = camera_views(p.camera);
  const auto& o = w.explicit_obstacles();
  for (std::size_t i = 0; i < inside.size(); ++i) {
    const IdRun r = run_of(s.ids, 80, o[i].id);
    ASSERT_GT(r.count, 0) << "pole at " << inside[i] << " rad";
    // the pole is in the view whose strip holds it, at that pinhole's column
    const PinholeView* view = nullptr;
    for (const auto& v : views)
      if (r.centre() >= v.x0 && r.centre() < v.x0 + v.width) view = &v;
    ASSERT_NE(view, nullptr);
    const double expected = view->x0 + column_of_slope(std::tan(inside[i] - view->yaw_offset_rad),
                                                       view->width, view->focal_px);
    EXPECT_NEAR(r.centre(), expected, 1.0) << "pole at " << inside[i] << " rad";
  }
  EXPECT_EQ(run_of(s.ids, 80, o[inside.size()].id).count, 0);
  EXPECT_EQ(run_of(s.ids, 80, o[inside.size() + 1].id).count, 0);
}

TEST(World, WithCameraChangesOnlyTheCamera) {
  const World w = World::from_preset("dense", 3);
  CameraParams c = w.params().camera;
  c.hfov_deg = 150.0;
  c.views = 3;
  const World wide = w.with_camera(c);
  EXPECT_EQ(wide.params().camera.views, 3);
  EXPECT_EQ(wide.params().camera.width, w.params().camera.width);
  EXPECT_EQ(w.params().camera.views, 1);  // the original is untouched
  EXPECT_EQ(wide.seed(), w.seed());
  std::vector<Obstacle> a, b;
  w.tile_obstacles(2, 1, a);
  wide.tile_obstacles(2, 1, b);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].id, b[i].id);
  EXPECT_EQ(wide.params().camera.spec().views, 3);
  c.views = 5;
  EXPECT_THROW(w.with_camera(c), Error);
  c.views = 1;  // one pinhole cannot see 175 degrees; three views can
  c.hfov_deg = 175.0;
  EXPECT_THROW(w.with_camera(c), Error);
  c.views = 3;
  EXPECT_NO_THROW(w.with_camera(c));
  EXPECT_EQ(load_world("dense", 3, {}).params().camera.views, 1);
  EXPECT_EQ(load_world("dense", 3, {150.0, 2}).params().camera.views, 2);
}

TEST(Renderer, IdBufferAgreesWithTheFrame) {
  const WorldParams p = test_params(320, 240, 93.0);
  const World with(p, {tree(4.0, -0.5, 0.2), tree(9.0, 2.0, 0.4)}, {}, 1);
  const World without(p, {}, {}, 1);
  const CameraPose pose{0.0, 0.0, 1.5, 0.0, 0.05};
  const Shot a = shoot(with, pose, 7), b = shoot(without, pose, 7);
  // same seed, same noise: the frames differ exactly where an obstacle is drawn
  int mismatch = 0, obstacle_px = 0;
  for (int r = 0; r < 240; ++r)
    for (int c = 0; c < 320; ++c) {
      const bool has = a.ids.at<std::int32_t>(r, c) != 0;
      const bool differs = a.frame.at<cv::Vec3b>(r, c) != b.frame.at<cv::Vec3b>(r, c);
      obstacle_px += has;
      mismatch += has != differs;
      EXPECT_EQ(b.ids.at<std::int32_t>(r, c), 0);
    }
  EXPECT_GT(obstacle_px, 3000);
  // a drawn pixel may by chance equal the background; allow a few
  EXPECT_LT(mismatch, obstacle_px / 100 + 5);
}

TEST(Renderer, RollTiltsVerticalTrunksByTheRollAngle) {
  const WorldParams p = test_params(320, 240, 93.0);
  const World w(p, {tree(6.0, 0.0, 0.2, 15.0)}, {}, 1);
  const double roll = 0.1;
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, roll});
  const std::int32_t id = w.explicit_obstacles()[0].id;
  for (const int row : {20, 70, 140}) {
    const IdRun r = run_of(s.ids, row, id);
    ASSERT_GT(r.count, 0) << row;
    // level column 0 is a = b tan(roll) in the rolled image (right side down: top to the left)
    const double expect = 159.5 + (row + 0.5 - 120.0) * std::tan(roll);
    EXPECT_NEAR(r.centre(), expect, 1.0) << row;
  }
}

TEST(Renderer, NearerTreesAreBiggerWithLowerBase) {
  const WorldParams p = test_params(320, 240, 93.0);
  const World w(p, {tree(3.0, 0.8, 0.2), tree(12.0, -2.0, 0.2)}, {}, 1);
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, 0.0});
  const auto& o = w.explicit_obstacles();
  const IdRun near = run_of(s.ids, 120, o[0].id), far = run_of(s.ids, 120, o[1].id);
  EXPECT_GT(near.count, 3 * far.count);
  const auto base = [&](const IdRun& r, std::int32_t id) {
    int b = -1;
    for (int row = 0; row < 240; ++row)
      if (s.ids.at<std::int32_t>(row, static_cast<int>(r.centre())) == id) b = row;
    return b;
  };
  EXPECT_GT(base(near, o[0].id), base(far, o[1].id) + 20);
}

TEST(Renderer, FramesAreDeterministicAndNoiseFollowsTheIndex) {
  const World w = World::from_preset("park", 5);
  const CameraPose pose{10.0, 2.0, 1.5, 0.3, -0.04};
  const Shot a = shoot(w, pose, 1), b = shoot(w, pose, 1), c = shoot(w, pose, 2);
  EXPECT_EQ(cv::norm(a.frame, b.frame, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.frame, c.frame, cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::norm(a.ids, c.ids, cv::NORM_INF), 0.0);
}

TEST(Renderer, ForestFramesHaveTextureAndSky) {
  // the paper's features need structure: trunks with edges, textured ground, bright sky
  const World w = World::from_preset("dense", 3);
  const Shot s = shoot(w, {0.0, 0.0, 1.5, 0.0, 0.0});
  ASSERT_EQ(s.frame.cols, 640);
  ASSERT_EQ(s.frame.rows, 360);
  cv::Mat grey;
  cv::Mat channels[3];
  cv::split(s.frame, channels);
  cv::Scalar mean, sd;
  cv::meanStdDev(channels[1], mean, sd);
  EXPECT_GT(sd[0], 15.0);
  int trees = 0;
  std::vector<std::int32_t> seen;
  for (int c = 0; c < 640; ++c) {
    const std::int32_t id = s.ids.at<std::int32_t>(180, c);
    if (id != 0 && (seen.empty() || seen.back() != id)) seen.push_back(id);
  }
  trees = static_cast<int>(seen.size());
  EXPECT_GT(trees, 10);
}

TEST(TileCache, GivesWhatTheWorldGives) {
  const World w = World::from_preset("dense", 6);
  TileCache cache(8);  // small: evictions happen
  std::vector<Obstacle> a, b;
  for (int i = 0; i < 30; ++i) {
    const Rect r{i * 7.0, i * 7.0 + 25.0, -6.0 + i, 6.0 + i};
    w.obstacles_in(r, a);
    cache.obstacles_in(w, r, b);
    ASSERT_EQ(a.size(), b.size()) << i;
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].id, b[k].id);
      EXPECT_EQ(a[k].x_m, b[k].x_m);
    }
  }
}

}  // namespace
}  // namespace forestpilot::sim
