// A short video file for the camera tests: `frames` frames of `width` x `height`, frame i filled
// with the colour (BGR) 10 * i, 100, 200, written as Motion JPEG in AVI through FFmpeg (which
// reads it back in the camera).
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>

namespace forestpilot::testing {

inline cv::Scalar test_video_colour(int i) {
  return cv::Scalar(10.0 * i, 100, 200);
}

inline bool write_test_video(const std::string& path, int frames, double fps, int width = 160,
                             int height = 120) {
  cv::VideoWriter out(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                      cv::Size(width, height));
  if (!out.isOpened()) return false;
  for (int i = 0; i < frames; ++i) out.write(cv::Mat(height, width, CV_8UC3, test_video_colour(i)));
  return true;
}

}  // namespace forestpilot::testing
