// Synthetic camera frames for the vision tests: deterministic for a seed.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace forestpilot::testing {

// A forest-like frame: sky gradient, textured ground, dark textured trunks of several widths,
// and fine noise, so that every feature group sees structure.
inline cv::Mat forest_like_frame(int width, int height, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat img(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    const double t = double(r) / height;
    const cv::Vec3b sky(static_cast<uchar>(230 - 60 * t), static_cast<uchar>(200 - 40 * t),
                        static_cast<uchar>(160 - 30 * t));
    const cv::Vec3b ground(static_cast<uchar>(40 + 30 * t), static_cast<uchar>(90 + 40 * t),
                           static_cast<uchar>(70 + 20 * t));
    for (int c = 0; c < width; ++c) img.at<cv::Vec3b>(r, c) = r < height * 0.45 ? sky : ground;
  }
  const int trunks = 5 + rng.uniform(0, 5);
  for (int i = 0; i < trunks; ++i) {
    const int cx = rng.uniform(0, width);
    const int half = rng.uniform(2, width / 12 + 3);
    const int bottom = rng.uniform(height / 2, height);
    const cv::Scalar bark(rng.uniform(20, 70), rng.uniform(30, 80), rng.uniform(40, 90));
    cv::rectangle(img, cv::Point(cx - half, 0), cv::Point(cx + half, bottom), bark, cv::FILLED);
  }
  // clouds and leaf litter: smooth texture at two scales, then sensor-like noise, all signed
  cv::Mat noisy;
  img.convertTo(noisy, CV_16SC3);
  for (int cell : {24, 6}) {
    cv::Mat coarse(height / cell + 2, width / cell + 2, CV_16SC3), texture;
    rng.fill(coarse, cv::RNG::NORMAL, 0, 18);
    cv::resize(coarse, texture, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
    noisy += texture;
  }
  cv::Mat signed_noise(height, width, CV_16SC3);
  rng.fill(signed_noise, cv::RNG::NORMAL, 0, 6);
  noisy += signed_noise;
  noisy.convertTo(img, CV_8UC3);
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.6);
  return img;
}

// Vertical stripes of the given period (px): intensity varies along x only.
inline cv::Mat vertical_stripes(int width, int height, int period) {
  cv::Mat img(height, width, CV_8UC3);
  for (int c = 0; c < width; ++c) {
    const uchar v = (c / (period / 2)) % 2 ? 200 : 40;
    img.col(c).setTo(cv::Scalar(v, v, v));
  }
  return img;
}

// `src` translated by (dx, dy) pixels: content moves right by dx and down by dy (edges replicated).
inline cv::Mat shifted(const cv::Mat& src, double dx, double dy) {
  cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::Mat out;
  cv::warpAffine(src, out, m, src.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace forestpilot::testing
