#include "forestpilot/sim/map.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace forestpilot::sim {

cv::Mat draw_map(const World& world, const std::vector<MapPoint>& path,
                 const std::vector<CollisionEvent>& collisions, const MapOptions& options) {
  const Rect& a = options.area;
  const double s = options.px_per_m;
  const int w = std::max(1, static_cast<int>(std::lround((a.xmax - a.xmin) * s)));
  const int h = std::max(1, static_cast<int>(std::lround((a.ymax - a.ymin) * s)));
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(215, 230, 225));
  const auto px = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround((x - a.xmin) * s)),
                     static_cast<int>(std::lround((a.ymax - y) * s)));
  };
  const auto rad = [&](double r) { return std::max(1, static_cast<int>(std::lround(r * s))); };
  // grid every 10 m
  for (double x = std::ceil(a.xmin / 10.0) * 10.0; x <= a.xmax; x += 10.0)
    cv::line(img, px(x, a.ymin), px(x, a.ymax), cv::Scalar(200, 210, 205), 1);
  for (double y = std::ceil(a.ymin / 10.0) * 10.0; y <= a.ymax; y += 10.0)
    cv::line(img, px(a.xmin, y), px(a.xmax, y), cv::Scalar(200, 210, 205), 1);
  std::vector<Obstacle> obs;
  world.obstacles_in(a, obs, options.scenario, true);
  // crowns first, faint
  cv::Mat crowns = img.clone();
  for (const auto& o : obs)
    if (o.kind == ObstacleKind::tree && o.crown_radius_m > 0.0)
      cv::circle(crowns, px(o.x_m, o.y_m), rad(o.crown_radius_m), cv::Scalar(150, 200, 160), -1,
                 cv::LINE_AA);
  cv::addWeighted(img, 0.6, crowns, 0.4, 0.0, img);
  for (const auto& o : obs) {
    const cv::Point c = px(o.x_m, o.y_m);
    switch (o.kind) {
      case ObstacleKind::tree:
        cv::circle(img, c, rad(o.radius_m),
                   o.is_thin_tree() ? cv::Scalar(0, 140, 255) : cv::Scalar(20, 50, 90), -1,
                   cv::LINE_AA);
        break;
      case ObstacleKind::branch:
        cv::line(img, px(o.x0_m, o.y0_m), px(o.x1_m, o.y1_m), cv::Scalar(30, 80, 130),
                 std::max(1, rad(2 * o.radius_m)), cv::LINE_AA);
        break;
      case ObstacleKind::foliage:
        cv::circle(img, c, rad(o.radius_m), cv::Scalar(40, 150, 40), -1, cv::LINE_AA);
        break;
      case ObstacleKind::bush:
        cv::circle(img, c, rad(o.radius_m), cv::Scalar(120, 210, 120), -1, cv::LINE_AA);
        break;
      case ObstacleKind::rock:
        cv::circle(img, c, rad(o.radius_m), cv::Scalar(130, 130, 130), -1, cv::LINE_AA);
        break;
      case ObstacleKind::pole:
        cv::circle(img, c, rad(o.radius_m), cv::Scalar(0, 0, 0), -1, cv::LINE_AA);
        break;
      case ObstacleKind::sign:
        cv::line(img, px(o.x0_m, o.y0_m), px(o.x1_m, o.y1_m), cv::Scalar(200, 60, 20), 2,
                 cv::LINE_AA);
        break;
    }
  }
  if (options.scenario >= 0) {
    const Scenario& sc = world.scenario(options.scenario);
    cv::circle(img, px(sc.goal_x_m, sc.goal_y_m), rad(0.3), cv::Scalar(220, 80, 0), 2, cv::LINE_AA);
  }
  for (std::size_t i = 1; i < path.size(); ++i) {
    if (path[i].jump) continue;
    cv::line(img, px(path[i - 1].x_m, path[i - 1].y_m), px(path[i].x_m, path[i].y_m),
             cv::Scalar(0, 0, 230), 2, cv::LINE_AA);
  }
  for (const auto& e : collisions) {
    const cv::Point c = px(e.x_m, e.y_m);
    const int k = 6;
    cv::line(img, c + cv::Point(-k, -k), c + cv::Point(k, k), cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
    cv::line(img, c + cv::Point(-k, k), c + cv::Point(k, -k), cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
  }
  return img;
}

}  // namespace forestpilot::sim
