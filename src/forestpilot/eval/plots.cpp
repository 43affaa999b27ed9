#include "forestpilot/eval/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace forestpilot::plots {
namespace {

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kWhite(255, 255, 255);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45,
          cv::Scalar color = kInk, bool centred = false) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, kFont, scale, 1, &base);
  if (centred) at.x -= sz.width / 2;
  cv::putText(img, s, at, kFont, scale, color, 1, cv::LINE_AA);
}

std::string number(double v) {
  char buf[32];
  if (std::abs(v) >= 100 || v == std::floor(v))
    std::snprintf(buf, sizeof(buf), "%.0f", v);
  else if (std::abs(v) >= 1)
    std::snprintf(buf, sizeof(buf), "%.1f", v);
  else
    std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

// A "nice" axis maximum above v.
double nice_max(double v) {
  if (!(v > 0)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= v) return m * p;
  return 10 * p;
}

struct Frame {
  cv::Mat img;
  cv::Rect area;  // plotting area
  double y_max = 1.0;
  int y_of(double v) const {
    return area.y + area.height - static_cast<int>(std::lround(v / y_max * area.height));
  }
};

Frame axes(const std::string& title, const std::string& y_label, cv::Size size, double y_max,
           const std::vector<Series>& legend) {
  Frame f;
  f.img = cv::Mat(size, CV_8UC3, kWhite);
  f.area = cv::Rect(70, 40, size.width - 90, size.height - 110);
  f.y_max = nice_max(y_max);
  text(f.img, title, {size.width / 2, 24}, 0.6, kInk, true);
  for (int i = 0; i <= 4; ++i) {
    const double v = f.y_max * i / 4;
    const int y = f.y_of(v);
    cv::line(f.img, {f.area.x, y}, {f.area.x + f.area.width, y}, kGrid, 1);
    text(f.img, number(v), {8, y + 4}, 0.4);
  }
  cv::line(f.img, {f.area.x, f.area.y}, {f.area.x, f.area.y + f.area.height}, kInk, 1);
  cv::line(f.img, {f.area.x, f.area.y + f.area.height},
           {f.area.x + f.area.width, f.area.y + f.area.height}, kInk, 1);
  if (!y_label.empty()) text(f.img, y_label, {8, f.area.y - 10}, 0.4);
  // legend along the bottom
  int x = f.area.x;
  for (const auto& s : legend) {
    cv::rectangle(f.img, cv::Rect(x, size.height - 22, 12, 12), s.color, cv::FILLED);
    text(f.img, s.name, {x + 16, size.height - 12}, 0.42);
    int base = 0;
    x += 30 + cv::getTextSize(s.name, kFont, 0.42, 1, &base).width;
  }
  return f;
}

double max_finite(const std::vector<Series>& series) {
  double m = 0.0;
  for (const auto& s : series)
    for (double v : s.values)
      if (std::isfinite(v)) m = std::max(m, v);
  return m;
}

}  // namespace

cv::Mat bar_chart(const std::string& title, const std::string& y_label,
                  const std::vector<std::string>& categories, const std::vector<Series>& series,
                  cv::Size size) {
  Frame f = axes(title, y_label, size, max_finite(series) * 1.1, series);
  const int groups = static_cast<int>(categories.size());
  if (groups == 0 || series.empty()) return f.img;
  const double group_w = static_cast<double>(f.area.width) / groups;
  const double bar_w = group_w * 0.8 / static_cast<double>(series.size());
  for (int g = 0; g < groups; ++g) {
    const int gx = f.area.x + static_cast<int>(g * group_w);
    text(f.img, categories[g], {gx + static_cast<int>(group_w / 2), f.area.y + f.area.height + 18},
         0.42, kInk, true);
    for (std::size_t s = 0; s < series.size(); ++s) {
      if (g >= static_cast<int>(series[s].values.size())) continue;
      const double v = series[s].values[g];
      if (std::isnan(v)) continue;
      const int x0 = gx + static_cast<int>(group_w * 0.1 + s * bar_w);
      const int x1 = x0 + std::max(2, static_cast<int>(bar_w) - 2);
      const bool inf = std::isinf(v);
      const int top = inf ? f.area.y : f.y_of(std::min(v, f.y_max));
      cv::rectangle(f.img, cv::Point(x0, top), cv::Point(x1, f.area.y + f.area.height),
                    series[s].color, cv::FILLED);
      text(f.img, inf ? "no fail." : number(v), {(x0 + x1) / 2, top - 4}, 0.36, kInk, true);
    }
  }
  return f.img;
}

cv::Mat stacked_shares(const std::string& title, const std::vector<std::string>& categories,
                       const std::vector<Series>& parts, cv::Size size) {
  Frame f = axes(title, "share", size, 1.0, parts);
  const int groups = static_cast<int>(categories.size());
  if (groups == 0) return f.img;
  const double group_w = static_cast<double>(f.area.width) / groups;
  for (int g = 0; g < groups; ++g) {
    double total = 0.0;
    for (const auto& p : parts)
      if (g < static_cast<int>(p.values.size()) && std::isfinite(p.values[g])) total += p.values[g];
    const int x0 = f.area.x + static_cast<int>(g * group_w + group_w * 0.2);
    const int x1 = f.area.x + static_cast<int>((g + 1) * group_w - group_w * 0.2);
    text(f.img, categories[g], {(x0 + x1) / 2, f.area.y + f.area.height + 18}, 0.42, kInk, true);
    if (total <= 0) {
      text(f.img, "none", {(x0 + x1) / 2, f.area.y + f.area.height - 8}, 0.4, kInk, true);
      continue;
    }
    double acc = 0.0;
    for (const auto& p : parts) {
      const double v = g < static_cast<int>(p.values.size()) ? p.values[g] : 0.0;
      if (!(v > 0)) continue;
      const int y_top = f.y_of((acc + v) / total), y_bot = f.y_of(acc / total);
      cv::rectangle(f.img, cv::Point(x0, y_top), cv::Point(x1, y_bot), p.color, cv::FILLED);
      if (y_bot - y_top > 14)
        text(f.img, number(100 * v / total) + "%", {(x0 + x1) / 2, (y_top + y_bot) / 2 + 4}, 0.38,
             kWhite, true);
      acc += v;
    }
  }
  return f.img;
}

cv::Mat line_chart(const std::string& title, const std::string& y_label,
                   const std::vector<std::string>& categories, const std::vector<Series>& series,
                   cv::Size size) {
  Frame f = axes(title, y_label, size, max_finite(series) * 1.15, series);
  const int n = static_cast<int>(categories.size());
  if (n == 0) return f.img;
  auto x_of = [&](int i) {
    return f.area.x + static_cast<int>((i + 0.5) * f.area.width / static_cast<double>(n));
  };
  for (int i = 0; i < n; ++i)
    text(f.img, categories[i], {x_of(i), f.area.y + f.area.height + 18}, 0.42, kInk, true);
  for (const auto& s : series) {
    cv::Point prev(-1, -1);
    for (int i = 0; i < n && i < static_cast<int>(s.values.size()); ++i) {
      const double v = s.values[i];
      if (std::isnan(v)) {
        prev = {-1, -1};
        continue;
      }
      const cv::Point p(x_of(i), std::isinf(v) ? f.area.y : f.y_of(std::min(v, f.y_max)));
      if (prev.x >= 0) cv::line(f.img, prev, p, s.color, 2, cv::LINE_AA);
      cv::circle(f.img, p, 4, s.color, cv::FILLED, cv::LINE_AA);
      text(f.img, std::isinf(v) ? "no fail." : number(v), {p.x + 6, p.y - 6}, 0.38);
      prev = p;
    }
  }
  return f.img;
}

cv::Mat hstack(const std::vector<cv::Mat>& images, const std::vector<std::string>& captions,
               int height) {
  std::vector<cv::Mat> scaled;
  int width = 0;
  for (const auto& im : images) {
    cv::Mat s;
    const double k = static_cast<double>(height) / im.rows;
    cv::resize(im, s, cv::Size(static_cast<int>(im.cols * k), height), 0, 0, cv::INTER_AREA);
    width += s.cols + 6;
    scaled.push_back(s);
  }
  cv::Mat out(height + 26, std::max(1, width), CV_8UC3, kWhite);
  int x = 0;
  for (std::size_t i = 0; i < scaled.size(); ++i) {
    scaled[i].copyTo(out(cv::Rect(x, 0, scaled[i].cols, height)));
    if (i < captions.size())
      text(out, captions[i], {x + scaled[i].cols / 2, height + 18}, 0.45, kInk, true);
    x += scaled[i].cols + 6;
  }
  return out;
}

cv::Mat vstack(const std::vector<cv::Mat>& images, int width) {
  std::vector<cv::Mat> scaled;
  int height = 0;
  for (const auto& im : images) {
    if (im.empty()) continue;
    cv::Mat s;
    const double k = static_cast<double>(width) / im.cols;
    cv::resize(im, s, cv::Size(width, static_cast<int>(im.rows * k)), 0, 0, cv::INTER_AREA);
    height += s.rows + 6;
    scaled.push_back(s);
  }
  cv::Mat out(std::max(1, height), width, CV_8UC3, kWhite);
  int y = 0;
  for (const auto& s : scaled) {
    s.copyTo(out(cv::Rect(0, y, width, s.rows)));
    y += s.rows + 6;
  }
  return out;
}

cv::Scalar failure_color(int type) {
  static const cv::Scalar colors[] = {{180, 110, 40},  // large tree: blue
                                      {40, 140, 250},  // thin tree: orange
                                      {40, 210, 240},  // leaves and branches: yellow
                                      {70, 170, 70},   // other: green
                                      {50, 50, 220}};  // too narrow FOV: red
  return colors[std::clamp(type, 0, 4)];
}

}  // namespace forestpilot::plots
