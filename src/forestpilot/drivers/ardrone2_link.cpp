#include "forestpilot/drivers/ardrone2_link.hpp"

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <numbers>
#include <optional>
#include <thread>

#include "forestpilot/drivers/ardrone2_protocol.hpp"
#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/latest_frame.hpp"
#include "forestpilot/drivers/link_clock.hpp"
#include "forestpilot/drivers/net.hpp"

namespace forestpilot::drivers {

namespace {

using namespace ardrone2;

class ArDrone2Link : public DroneLink {
 public:
  ArDrone2Link(const VehicleUrl& url, const ArDrone2Options& options)
      : url_(url),
        options_(options),
        at_to_{url.host, url.command_port},
        navdata_to_{url.host, url.state_port} {}

  ~ArDrone2Link() override {
    quit_ = true;
    for (auto* t : {&navdata_, &video_})
      if (t->joinable()) t->join();
  }

  std::string name() const override {
    return "AR.Drone 2.0 at " + url_.host + ":" + std::to_string(url_.command_port);
  }
  CameraSpec stream_camera() const override {
    CameraSpec c = kArDrone2Camera;
    if (url_.hfov_deg > 0) c.hfov_deg = url_.hfov_deg;
    return c;
  }
  double command_period_s() const override { return options_.command_period_s; }
  double now_s() const override { return clock_.now_s(); }

  LinkCheck connect(double timeout_s) override {
    at_.emplace(UdpSocket::bind("0.0.0.0", 0));
    navdata_socket_.emplace(UdpSocket::bind("0.0.0.0", 0));
    navdata_ = std::thread([this] { receive_navdata(); });
    LinkCheck check;
    const double deadline = now_s() + timeout_s;

    // 1. wake navdata up: one datagram to its port, resent until a packet arrives
    while (now_s() < deadline && telemetry().received_s < 0) {
      const std::uint8_t wake[4] = {1, 0, 0, 0};
      navdata_socket_->send_to(navdata_to_, std::span<const std::uint8_t>(wake, 4));
      wait_for([&] { return telemetry_.received_s >= 0; }, 0.3);
    }
    if (telemetry().received_s < 0) {
      check.missing = "no navdata from UDP " + navdata_to_.str();
      return check;
    }
    // 2. demo navdata, acknowledged: the command-ack bit set, then cleared with AT*CTRL=5
    if (!configure("general:navdata_demo", "TRUE", deadline) ||
        !configure("video:video_channel", "0", deadline)) {
      check.missing = "no acknowledgement of AT*CONFIG on UDP " + at_to_.str();
      return check;
    }
    check.command = true;
    // 3. video: PaVE over TCP
    try {
      video_stream_.emplace(
          TcpStream::connect({url_.host, url_.video_port}, std::max(0.1, deadline - now_s())));
    } catch (const std::exception& e) {
      check.missing = std::string("video: ") + e.what();
      return check;
    }
    video_ = std::thread([this] { receive_video(); });
    return check;
  }

  Telemetry telemetry() const override {
    std::lock_guard lock(mutex_);
    return telemetry_;
  }
  bool frame(std::int64_t after_index, cv::Mat& out, std::int64_t& index,
             double& received_s) const override {
    return latest_.get(after_index, out, index, received_s);
  }
  double last_frame_s() const override { return latest_.received_s(); }

  // Every command takes the send lock for its sequence numbers and its datagram, so that the
  // drone never receives a lower sequence number after a higher one (it would drop it).
  void takeoff() override {
    std::lock_guard lock(send_mutex_);
    send(at_ftrim(next_seq()) + at_ref(next_seq(), Ref::takeoff));
    taking_off_ = true;
  }
  void land() override {
    std::lock_guard lock(send_mutex_);
    taking_off_ = false;
    send(at_ref(next_seq(), Ref::land));
  }
  void emergency() override {
    // the emergency bit toggles the drone's emergency state: send it only while the drone does
    // not report emergency, and not faster than its navdata can tell (one packet in 0.3 s)
    std::lock_guard lock(send_mutex_);
    taking_off_ = false;
    const double now = now_s();
    if (telemetry().emergency || now - last_emergency_s_ < 0.3) return;
    last_emergency_s_ = now;
    send(at_ref(next_seq(), Ref::emergency));
  }
  void move(const Motion& m) override {
    std::lock_guard lock(send_mutex_);
    std::string packet;
    // the watchdog: after 2 s without commands the drone sets its bit; AT*COMWDG resets it
    if (telemetry().received_s >= 0 && (drone_state() & state_bit::com_watchdog))
      packet += at_comwdg(next_seq());
    if (m.lateral == 0.0 && m.forward == 0.0) {
      packet += at_pcmd(next_seq(), false, 0, 0, 0, 0);
    } else {
      const auto roll = static_cast<float>(-options_.lateral_tilt * m.lateral);
      const auto pitch = static_cast<float>(-options_.forward_tilt * m.forward);
      packet += at_pcmd(next_seq(), true, roll, pitch, 0, 0);
    }
    // keep saying "fly": a REF lost at takeoff is repeated
    if (taking_off_) packet += at_ref(next_seq(), Ref::takeoff);
    send(packet);
  }

 private:
  std::uint32_t next_seq() { return seq_.fetch_add(1) + 1; }
  void send(const std::string& packet) { at_->send_to(at_to_, packet); }
  void send_locked(const std::string& packet) {
    std::lock_guard lock(send_mutex_);
    send(packet);
  }
  std::uint32_t drone_state() const {
    std::lock_guard lock(mutex_);
    return drone_state_;
  }

  template <class Pred>
  bool wait_for(Pred pred, double timeout_s) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), pred);
  }

  // AT*CONFIG with the SDK's acknowledgement handshake, resent every 0.3 s until acknowledged.
  bool configure(const std::string& key, const std::string& value, double deadline) {
    // an acknowledgement left over from an earlier session is cleared first
    while (now_s() < deadline && (drone_state() & state_bit::command_ack)) {
      send_locked(at_ctrl(next_seq(), 5, 0));
      wait_for([&] { return (drone_state_ & state_bit::command_ack) == 0; }, 0.3);
    }
    while (now_s() < deadline) {
      send_locked(at_config(next_seq(), key, value));
      if (wait_for([&] { return (drone_state_ & state_bit::command_ack) != 0; }, 0.3)) {
        while (now_s() < deadline) {
          send_locked(at_ctrl(next_seq(), 5, 0));
          if (wait_for([&] { return (drone_state_ & state_bit::command_ack) == 0; }, 0.3))
            return true;
        }
      }
    }
    return false;
  }

  void receive_navdata() {
    std::vector<std::uint8_t> buf(4096);
    std::string error;
    while (!quit_) {
      const auto n = navdata_socket_->receive(buf, 0.1);
      if (!n) continue;
      Navdata nd;
      if (!parse_navdata({buf.data(), *n}, nd, &error)) continue;
      std::lock_guard lock(mutex_);
      drone_state_ = nd.drone_state;
      telemetry_.received_s = now_s();
      telemetry_.flying = (nd.drone_state & state_bit::flying) != 0;
      telemetry_.emergency = (nd.drone_state & state_bit::emergency) != 0;
      if (telemetry_.flying) taking_off_ = false;
      if (nd.demo) {
        // the drone's frame: vy + right, psi + clockwise (milli-degrees); REP 103 is + left
        telemetry_.lateral_velocity_mps = -nd.demo->vy_mmps / 1000.0;
        telemetry_.yaw_rad = -nd.demo->yaw_mdeg / 1000.0 * std::numbers::pi / 180.0;
        telemetry_.altitude_m = nd.demo->altitude_mm / 1000.0;
        telemetry_.battery_percent = nd.demo->battery_percent;
      }
      cv_.notify_all();
    }
  }

  void receive_video() {
    H264Decoder decoder;
    PaveStream stream;
    PaveFrame f;
    std::vector<std::uint8_t> buf(65536);
    while (!quit_) {
      const auto n = video_stream_->read_some(buf, 0.1);
      if (!n) continue;
      if (*n == 0) break;  // the drone closed the stream
      stream.feed({buf.data(), *n});
      while (stream.next(f)) {
        if (!decoder.decode_access_unit(f.payload)) continue;
        latest_.put(decoder.latest(), decoder.frames() - 1, now_s());
      }
    }
  }

  VehicleUrl url_;
  ArDrone2Options options_;
  Endpoint at_to_, navdata_to_;
  LinkClock clock_;
  std::optional<UdpSocket> at_, navdata_socket_;
  std::optional<TcpStream> video_stream_;
  std::thread navdata_, video_;
  std::atomic<bool> quit_{false};
  std::atomic<std::uint32_t> seq_{0};
  std::atomic<bool> taking_off_{false};
  std::mutex send_mutex_;  // sequence numbers and their datagram, in order
  double last_emergency_s_ = -1.0;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::uint32_t drone_state_ = 0;
  Telemetry telemetry_;
  LatestFrame latest_;
};

}  // namespace

std::unique_ptr<DroneLink> make_ardrone2_link(const VehicleUrl& url,
                                              const ArDrone2Options& options) {
  return std::make_unique<ArDrone2Link>(url, options);
}

DroneKind ardrone2_drone_kind() {
  DroneKind k;
  k.scheme = "ardrone2";
  k.title = "AR.Drone 2.0";
  k.summary =
      "Parrot AR.Drone 2.0: AT commands UDP 5556, navdata UDP 5554 and video TCP 5555 on the drone";
  k.default_host = "192.168.1.1";
  k.command_port = 5556;
  k.state_port = 5554;
  k.video_port = 5555;
  k.camera = kArDrone2Camera;
  k.gains = {{"lateral-tilt", "roll at a full lateral command (fraction of the maximum tilt)",
              ArDrone2Options{}.lateral_tilt, 0.0, 1.0}};
  k.make_link = [](const VehicleUrl& url, const DroneGains& gains) {
    ArDrone2Options o;
    o.lateral_tilt = drone_kind("ardrone2").gain(gains, "lateral-tilt");
    return make_ardrone2_link(url, o);
  };
  return k;
}

}  // namespace forestpilot::drivers
