// Small chart primitives drawn with OpenCV, for the report's figures (PNG).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace forestpilot::plots {

struct Series {
  std::string name;
  std::vector<double> values;  // one per category; NaN = missing, +inf drawn as an arrow at the top
  cv::Scalar color;
};

// Grouped bars: one group per category, one bar per series.
cv::Mat bar_chart(const std::string& title, const std::string& y_label,
                  const std::vector<std::string>& categories, const std::vector<Series>& series,
                  cv::Size size = {760, 420});

// Stacked bars of shares (each category's values are normalized to 1; all zero = empty bar).
cv::Mat stacked_shares(const std::string& title, const std::vector<std::string>& categories,
                       const std::vector<Series>& parts, cv::Size size = {760, 420});

// Lines over the categories (x = index).
cv::Mat line_chart(const std::string& title, const std::string& y_label,
                   const std::vector<std::string>& categories, const std::vector<Series>& series,
                   cv::Size size = {760, 420});

// Images side by side (same height; scaled to it) with captions underneath.
cv::Mat hstack(const std::vector<cv::Mat>& images, const std::vector<std::string>& captions,
               int height = 240);
// Images one above the other (same width; scaled to it).
cv::Mat vstack(const std::vector<cv::Mat>& images, int width);

// The paper's colours of the failure types: blue, orange, yellow, green, red (BGR).
cv::Scalar failure_color(int type);

}  // namespace forestpilot::plots
