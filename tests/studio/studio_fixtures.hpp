// Recordings and helpers shared by the studio's tests.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "forestpilot/data/recording.hpp"
#include "forestpilot/studio/live_view.hpp"

namespace forestpilot::testing {

inline FeatureLayout studio_layout() {
  return FeatureLayout(2, 1, {{"a", 3, true}, {"b", 2, false}});
}

// A recording of `segments` segments of `frames` frames each at 10 Hz, every frame with a JPEG
// image (a bar whose position is the frame index), a policy command of -0.5 and, on frames
// listed in `expert_labelled`, an expert label.
inline void write_studio_recording(const std::string& path, int segments, int frames,
                                   bool images = true) {
  Recorder rec(path, studio_layout(), {"test-forest", 5, CameraSpec{64, 48, 10, 90}},
               {.frames = images ? FrameEncoding::jpeg : FrameEncoding::none});
  std::vector<float> x(studio_layout().dim(), 0.25f);
  std::vector<unsigned char> jpeg;
  for (int s = 0; s < segments; ++s) {
    rec.begin_segment({.flight_id = 1, .iteration = 2, .pilot = "policy-1", .world = "w"});
    for (int i = 0; i < frames; ++i) {
      cv::Mat img(48, 64, CV_8UC3, cv::Scalar(30, 60, 90));
      cv::rectangle(img, {i % 64, 0}, {i % 64 + 3, 47}, cv::Scalar(255, 255, 255), cv::FILLED);
      if (images) encode_frame(img, rec.options(), jpeg);
      FrameRecord f;
      f.frame_index = i;
      f.time_s = 0.1 * i;
      f.features = x;
      f.command = -0.5;
      f.policy_command = -0.5;
      f.image = jpeg;
      rec.add_frame(f);
    }
    rec.commit_segment();
  }
}

// The page, as a script: sends the person's input every 50 ms until stopped.
class ScriptedPage {
 public:
  ScriptedPage(studio::LiveView& live, std::function<bool(double)> takeover,
               std::function<double(double)> command)
      : thread_([this, &live, takeover, command] {
          const auto start = std::chrono::steady_clock::now();
          while (!stop_) {
            const double t =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            live.input(command(t), takeover(t), false, false);
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
          }
        }) {}
  ~ScriptedPage() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace forestpilot::testing
