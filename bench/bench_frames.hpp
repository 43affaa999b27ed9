// Synthetic camera frames for the benchmarks: blurred colour noise with dark vertical bars
// (trunk-like edges), and copies shifted by whole pixels, so that optical flow has work to do.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "forestpilot/core/rng.hpp"

namespace forestpilot::bench {

// `count` frames of width x height, frame i shifted i pixels to the right of frame 0.
inline std::vector<cv::Mat> shifted_frames(int width, int height, int count) {
  Rng rng(1);
  cv::Mat base(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      base.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uchar>(rng.below(256)), static_cast<uchar>(rng.below(256)),
                    static_cast<uchar>(rng.below(256)));
  cv::GaussianBlur(base, base, cv::Size(0, 0), 2.0);
  for (int i = 0; i < 8; ++i) {
    const int x = static_cast<int>(rng.below(width)),
              w = 4 + static_cast<int>(rng.below(width / 8));
    cv::rectangle(base, cv::Rect(x, 0, w, height * 3 / 4), cv::Scalar(40, 50, 60), cv::FILLED);
  }
  std::vector<cv::Mat> out{base};
  for (int i = 1; i < count; ++i) {
    cv::Mat moved;
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, static_cast<double>(i), 0, 1, 0.0);
    cv::warpAffine(base, moved, m, base.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    out.push_back(moved);
  }
  return out;
}

}  // namespace forestpilot::bench
