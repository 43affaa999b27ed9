#include "forestpilot/drivers/tello_link.hpp"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/latest_frame.hpp"
#include "forestpilot/drivers/link_clock.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/tello_protocol.hpp"

namespace forestpilot::drivers {

namespace {

constexpr std::size_t kTelloVideoDatagram = 1460;

class TelloLink : public DroneLink {
 public:
  TelloLink(const VehicleUrl& url, const TelloOptions& options)
      : url_(url), options_(options), drone_{url.host, url.command_port} {}

  ~TelloLink() override {
    quit_ = true;
    for (auto* t : {&replies_, &state_, &video_})
      if (t->joinable()) t->join();
  }

  std::string name() const override {
    return "Tello at " + url_.host + ":" + std::to_string(url_.command_port);
  }
  CameraSpec stream_camera() const override {
    CameraSpec c = kTelloCamera;
    if (url_.hfov_deg > 0) c.hfov_deg = url_.hfov_deg;
    return c;
  }
  double command_period_s() const override { return options_.command_period_s; }
  double now_s() const override { return clock_.now_s(); }

  LinkCheck connect(double timeout_s) override {
    // sockets first: state and video arrive on this computer's ports
    commands_ = UdpSocket::bind("0.0.0.0", 0);
    state_socket_ = UdpSocket::bind("0.0.0.0", url_.state_port);
    video_socket_ = UdpSocket::bind("0.0.0.0", url_.video_port);
    replies_ = std::thread([this] { receive_replies(); });
    state_ = std::thread([this] { receive_state(); });
    video_ = std::thread([this] { receive_video(); });

    LinkCheck check;
    const double deadline = now_s() + timeout_s;
    // SDK mode, then the video stream; each resent every 0.5 s until answered
    std::string reply;
    while (now_s() < deadline && !check.command)
      check.command = request("command", std::min(0.5, deadline - now_s()), &reply);
    bool stream = false;
    while (check.command && now_s() < deadline && !stream)
      stream = request("streamon", std::min(0.5, deadline - now_s()), &reply);
    if (!check.command)
      check.missing = "no 'ok' to 'command' from UDP " + drone_.str();
    else if (!stream)
      check.missing = "no 'ok' to 'streamon' from UDP " + drone_.str();
    if (!stream) check.command = false;
    if (check.command)
      check.missing = "state expected on UDP port " + std::to_string(url_.state_port) +
                      ", video on UDP port " + std::to_string(url_.video_port);
    return check;
  }

  Telemetry telemetry() const override {
    std::lock_guard lock(mutex_);
    Telemetry t = telemetry_;
    t.flying = flying_;  // the reply to takeoff says so; the state string has no such field
    return t;
  }

  bool frame(std::int64_t after_index, cv::Mat& out, std::int64_t& index,
             double& received_s) const override {
    return latest_.get(after_index, out, index, received_s);
  }
  double last_frame_s() const override { return latest_.received_s(); }

  void takeoff() override { send_async("takeoff"); }
  void land() override { send_async("land"); }
  void emergency() override { send_async("emergency"); }
  void move(const Motion& m) override {
    const int a = static_cast<int>(std::lround(-options_.lateral_percent * m.lateral));
    const int b = static_cast<int>(std::lround(options_.forward_percent * m.forward));
    commands_->send_to(drone_, tello::rc_command(a, b, 0, 0));
  }

 private:
  // Sends `cmd` and waits for its reply; true on "ok".
  bool request(const std::string& cmd, double timeout_s, std::string* reply) {
    std::unique_lock lock(mutex_);
    const std::int64_t before = replies_seen_;
    pending_ = cmd;
    lock.unlock();
    commands_->send_to(drone_, cmd);
    lock.lock();
    const bool got = reply_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                        [&] { return replies_seen_ > before; });
    if (!got) return false;
    if (reply) *reply = last_reply_.text;
    return last_reply_.kind == tello::ReplyKind::ok;
  }

  // Takeoff, land and emergency answer "ok" when done (seconds later): the reply thread notes it.
  void send_async(const std::string& cmd) {
    {
      std::lock_guard lock(mutex_);
      pending_ = cmd;
    }
    commands_->send_to(drone_, cmd);
  }

  void receive_replies() {
    std::vector<std::uint8_t> buf(2048);
    std::string error;
    while (!quit_) {
      const auto n = commands_->receive(buf, 0.1);
      if (!n) continue;
      tello::Reply r;
      if (!tello::parse_reply({buf.data(), *n}, r, &error)) continue;
      std::lock_guard lock(mutex_);
      last_reply_ = r;
      ++replies_seen_;
      if (r.kind == tello::ReplyKind::ok) {
        if (pending_ == "takeoff") flying_ = true;
        if (pending_ == "land" || pending_ == "emergency") flying_ = false;
      }
      reply_cv_.notify_all();
    }
  }

  void receive_state() {
    std::vector<std::uint8_t> buf(2048);
    std::string error;
    while (!quit_) {
      const auto n = state_socket_->receive(buf, 0.1);
      if (!n) continue;
      tello::State s;
      if (!tello::parse_state({buf.data(), *n}, s, &error)) continue;
      std::lock_guard lock(mutex_);
      telemetry_.received_s = now_s();
      telemetry_.lateral_velocity_mps = tello::lateral_velocity_left_mps(s);
      telemetry_.yaw_rad = tello::yaw_left_rad(s);
      telemetry_.altitude_m = s.h / 100.0;
      telemetry_.battery_percent = s.bat;
      telemetry_.flying = flying_;
    }
  }

  void receive_video() {
    H264Decoder decoder;
    std::vector<std::uint8_t> buf(65536);
    while (!quit_) {
      const auto n = video_socket_->receive(buf, 0.1);
      if (!n) continue;
      // a datagram shorter than the Tello's 1460 bytes ends a frame: decode it now, not when
      // the next one begins
      int decoded = decoder.feed({buf.data(), *n});
      if (*n < kTelloVideoDatagram) decoded += decoder.flush();
      if (decoded > 0) {
        latest_.put(decoder.latest(), decoder.frames() - 1, now_s());
      }
    }
  }

  VehicleUrl url_;
  TelloOptions options_;
  Endpoint drone_;
  LinkClock clock_;
  std::optional<UdpSocket> commands_, state_socket_, video_socket_;
  std::thread replies_, state_, video_;
  std::atomic<bool> quit_{false};

  mutable std::mutex mutex_;
  std::condition_variable reply_cv_;
  std::string pending_;
  tello::Reply last_reply_;
  std::int64_t replies_seen_ = 0;
  bool flying_ = false;
  Telemetry telemetry_;
  LatestFrame latest_;
};

}  // namespace

std::unique_ptr<DroneLink> make_tello_link(const VehicleUrl& url, const TelloOptions& options) {
  return std::make_unique<TelloLink>(url, options);
}

DroneKind tello_drone_kind() {
  DroneKind k;
  k.scheme = "tello";
  k.title = "Tello";
  k.summary =
      "Ryze/DJI Tello: SDK commands UDP 8889; state UDP 8890 and video UDP 11111 on this computer";
  k.default_host = "192.168.10.1";
  k.command_port = 8889;
  k.state_port = 8890;
  k.video_port = 11111;
  k.camera = kTelloCamera;
  k.gains = {{"lateral-percent", "rc left-right input at a full lateral command (%)",
              TelloOptions{}.lateral_percent, 0.0, 100.0}};
  k.make_link = [](const VehicleUrl& url, const DroneGains& gains) {
    TelloOptions o;
    o.lateral_percent = drone_kind("tello").gain(gains, "lateral-percent");
    return make_tello_link(url, o);
  };
  return k;
}

}  // namespace forestpilot::drivers
