// A drone kind that forestpilot does not ship, registered from the tests: `fakecopter://HOST`,
// whose link is in the test (no sockets). It shows that a new kind is a description and a
// registration (drivers/drone_kind.hpp), with nothing in drivers/, field/ or apps/ naming it.
//
// The link answers at once, flies when told to take off, reports that it flies, and makes a grey
// frame at the stream's rate; everything it was asked to do is written into FakeDroneLog, with
// the lateral input as the link's gain made it.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/link_clock.hpp"

namespace forestpilot::testing {

// What the fake drones were asked to do (every link the kind made, since the last clear()).
struct FakeDroneLog {
  std::mutex mutex;
  std::vector<std::string> hosts;  // of the links made, in order
  std::vector<double> gains;       // the lateral gain each link was made with
  int connects = 0, takeoffs = 0, lands = 0, emergencies = 0;
  std::vector<double> lateral_inputs;  // move(): the lateral input after the gain
  void clear() {
    std::lock_guard lock(mutex);
    hosts.clear();
    gains.clear();
    connects = takeoffs = lands = emergencies = 0;
    lateral_inputs.clear();
  }
};

inline FakeDroneLog& fake_drone_log() {
  static FakeDroneLog log;
  return log;
}

class FakeLink : public drivers::DroneLink {
 public:
  FakeLink(const drivers::VehicleUrl& url, double lateral_scale, const CameraSpec& camera)
      : url_(url), scale_(lateral_scale), camera_(camera) {
    if (url_.hfov_deg > 0) camera_.hfov_deg = url_.hfov_deg;
  }
  std::string name() const override {
    return "Fake copter at " + url_.host + ":" + std::to_string(url_.command_port);
  }
  CameraSpec stream_camera() const override { return camera_; }
  double command_period_s() const override { return 0.05; }
  drivers::LinkCheck connect(double) override {
    record([](FakeDroneLog& l) { ++l.connects; });
    return {true, true, true, {}};
  }
  drivers::Telemetry telemetry() const override {
    drivers::Telemetry t;
    t.received_s = now_s();
    std::lock_guard lock(mutex_);
    t.flying = flying_;
    t.altitude_m = flying_ ? 1.5 : 0.0;
    t.battery_percent = 90.0;
    return t;
  }
  bool frame(std::int64_t after_index, cv::Mat& out, std::int64_t& index,
             double& received_s) const override {
    const double t = now_s();
    const auto i = static_cast<std::int64_t>(std::floor(t * camera_.rate_hz));
    if (i <= after_index) return false;
    // a horizontal gradient that drifts, so that the flow features see something
    out.create(camera_.height, camera_.width, CV_8UC3);
    for (int y = 0; y < out.rows; ++y)
      for (int x = 0; x < out.cols; ++x)
        out.at<cv::Vec3b>(y, x) = cv::Vec3b::all(static_cast<std::uint8_t>((x + 2 * i) % 256));
    index = i;
    received_s = t;
    return true;
  }
  double last_frame_s() const override { return now_s(); }
  void takeoff() override {
    {
      std::lock_guard lock(mutex_);
      flying_ = true;
    }
    record([](FakeDroneLog& l) { ++l.takeoffs; });
  }
  void land() override {
    {
      std::lock_guard lock(mutex_);
      flying_ = false;
    }
    record([](FakeDroneLog& l) { ++l.lands; });
  }
  void emergency() override {
    land();
    record([](FakeDroneLog& l) { ++l.emergencies; });
  }
  void move(const drivers::Motion& m) override {
    const double input = scale_ * m.lateral;
    record([&](FakeDroneLog& l) { l.lateral_inputs.push_back(input); });
  }
  double now_s() const override { return clock_.now_s(); }

 private:
  template <class F>
  static void record(F&& f) {
    FakeDroneLog& log = fake_drone_log();
    std::lock_guard lock(log.mutex);
    f(log);
  }

  drivers::VehicleUrl url_;
  double scale_;
  CameraSpec camera_;
  drivers::LinkClock clock_;
  mutable std::mutex mutex_;
  bool flying_ = false;
};

// The fake kind's description.
inline drivers::DroneKind fake_drone_description() {
  drivers::DroneKind k;
  k.scheme = "fakecopter";
  k.title = "Fake copter";
  k.summary = "a drone of the tests: commands 7001, state 7002 and video 7003";
  k.default_host = "10.1.2.3";
  k.command_port = 7001;
  k.state_port = 7002;
  k.video_port = 7003;
  k.camera = {320, 240, 15.0, 70.0};
  k.gains = {{"lateral-scale", "lateral input at a full lateral command", 0.5, 0.0, 2.0}};
  k.make_link = [](const drivers::VehicleUrl& url, const drivers::DroneGains& gains) {
    const drivers::DroneKind& self = drivers::drone_kind("fakecopter");
    const double scale = self.gain(gains, "lateral-scale");
    {
      FakeDroneLog& log = fake_drone_log();
      std::lock_guard lock(log.mutex);
      log.hosts.push_back(url.host);
      log.gains.push_back(scale);
    }
    return std::make_unique<FakeLink>(url, scale, self.camera);
  };
  return k;
}

// Registers the fake kind once per test program and returns it.
inline const drivers::DroneKind& fake_drone_kind() {
  static std::once_flag once;
  std::call_once(once, [] { drivers::register_drone_kind(fake_drone_description()); });
  return drivers::drone_kind("fakecopter");
}

}  // namespace forestpilot::testing
