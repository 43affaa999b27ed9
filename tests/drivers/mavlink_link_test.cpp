// Tests src/forestpilot/drivers/mavlink_link.{hpp,cpp} against a scripted PX4 on loopback: the
// telemetry's conversion to REP 103, the takeoff sequence (arm, takeoff, a stream of setpoints,
// offboard), the body-velocity setpoints of a motion, and what the link does when the autopilot
// leaves offboard in the air (a person's RC took over): it stops nothing, and never asks for
// offboard again.
#include "forestpilot/drivers/mavlink_link.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numbers>
#include <opencv2/core.hpp>
#include <thread>

#include "forestpilot/drivers/h264.hpp"
#include "forestpilot/drivers/mavlink_protocol.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/rtp_h264.hpp"
#include "test_ports.hpp"

namespace forestpilot::drivers {
namespace {

namespace mav = mavlink;
using testing::free_port;

// A PX4 that answers every command, flies at once, and can be told to leave offboard.
class ScriptedPx4 {
 public:
  ScriptedPx4() : command_port_(free_port()), state_port_(free_port()), video_port_(free_port()) {
    socket_ = UdpSocket::bind("127.0.0.1", command_port_);
    thread_ = std::thread([this] { run(); });
  }
  ~ScriptedPx4() {
    quit_ = true;
    thread_.join();
  }
  VehicleUrl url() const {
    VehicleUrl u;
    u.scheme = "px4";
    u.host = "127.0.0.1";
    u.command_port = command_port_;
    u.state_port = state_port_;
    u.video_port = video_port_;
    return u;
  }
  void leave_offboard() { leave_ = true; }
  int set_mode_requests() const { return set_modes_; }
  // HEARTBEATs of an onboard controller (MAV_TYPE_ONBOARD_CONTROLLER, component 191)
  int companion_heartbeats() const { return heartbeats_; }
  // MAV_CMD_SET_MESSAGE_INTERVAL requests for 20 Hz (50000 us)
  int requests_at_20_hz() const { return intervals_; }
  mav::SetPositionTargetLocalNed last_setpoint() const {
    std::lock_guard lock(mutex_);
    return setpoint_;
  }

 private:
  template <class M>
  void send(const M& m) {
    header_.seq = static_cast<std::uint8_t>(header_.seq + 1);
    socket_.send_to({"127.0.0.1", state_port_}, mav::encode_frame(header_, m));
  }
  void handle(const mav::Frame& f) {
    if (mav::Heartbeat h; mav::decode(f, h)) {
      if (h.type == mav::mav_type::onboard_controller &&
          f.compid == mav::mav_component::onboard_computer)
        ++heartbeats_;
      return;
    }
    if (mav::SetPositionTargetLocalNed sp; mav::decode(f, sp)) {
      std::lock_guard lock(mutex_);
      setpoint_ = sp;
      return;
    }
    mav::CommandLong c;
    if (!mav::decode(f, c)) return;
    if (c.command == mav::mav_cmd::component_arm_disarm) armed_ = c.param1 == 1.0f;
    if (c.command == mav::mav_cmd::nav_takeoff) in_air_ = true;
    if (c.command == mav::mav_cmd::set_message_interval && c.param2 == 50000.0f) ++intervals_;
    if (c.command == mav::mav_cmd::do_set_mode) {
      ++set_modes_;
      mode_ = mav::px4_custom_mode(static_cast<std::uint8_t>(c.param2));
    }
    mav::CommandAck a;
    a.command = c.command;
    a.result = mav::mav_result::accepted;
    send(a);
  }
  void run() {
    H264Encoder encoder({.width = 64, .height = 48, .rate_hz = 10, .gop = 1});
    rtp::H264Packetizer video(7);
    UdpSocket video_out = UdpSocket::bind("127.0.0.1", 0);
    cv::Mat frame(48, 64, CV_8UC3, cv::Scalar(80, 120, 40));
    mav::Parser parser;
    std::vector<std::uint8_t> buf(2048);
    for (int tick = 0; !quit_; ++tick) {
      while (const auto n = socket_.receive(buf, 0.02)) {
        std::span<const std::uint8_t> in(buf.data(), *n);
        mav::ParseResult r;
        while (parser.next(in, r))
          if (r.event == mav::Event::frame) handle(r.frame);
        while (parser.flush(r))
          if (r.event == mav::Event::frame) handle(r.frame);
      }
      if (leave_) mode_ = mav::px4_custom_mode(mav::px4_main_mode::posctl);
      mav::Heartbeat h;
      h.type = mav::mav_type::quadrotor;
      h.autopilot = mav::mav_autopilot::px4;
      h.base_mode =
          mav::mav_mode_flag::custom_mode_enabled | (armed_ ? mav::mav_mode_flag::safety_armed : 0);
      h.custom_mode = mode_;
      send(h);
      // heading 90 deg clockwise (east), flying 2 m/s east and 0.5 m/s south: 2 m/s forward and
      // 0.5 m/s to the right, so 0.5 m/s to the left is -0.5; 3 m up
      mav::Attitude a;
      a.yaw = static_cast<float>(std::numbers::pi / 2);
      send(a);
      mav::LocalPositionNed p;
      p.vx = -0.5f;
      p.vy = 2.0f;
      p.z = -3.0f;
      send(p);
      mav::ExtendedSysState e;
      e.landed_state = in_air_ ? mav::mav_landed_state::in_air : mav::mav_landed_state::on_ground;
      send(e);
      mav::SysStatus s;
      s.battery_remaining = 76;
      send(s);
      if (tick % 2 == 0)
        for (const auto& packet : video.packetize(encoder.encode(frame), 9000u * tick))
          video_out.send_to({"127.0.0.1", video_port_}, packet);
    }
  }

  int command_port_, state_port_, video_port_;
  UdpSocket socket_;
  std::thread thread_;
  std::atomic<bool> quit_{false}, leave_{false}, armed_{false}, in_air_{false};
  std::atomic<int> set_modes_{0}, heartbeats_{0}, intervals_{0};
  std::atomic<std::uint32_t> mode_{
      mav::px4_custom_mode(mav::px4_main_mode::auto_, mav::px4_auto_sub_mode::loiter)};
  mav::Header header_{.seq = 0, .sysid = 1, .compid = mav::mav_component::autopilot1};
  mutable std::mutex mutex_;
  mav::SetPositionTargetLocalNed setpoint_;
};

// Waits until `done` holds, at most `limit_s`.
template <typename Done>
bool eventually(Done done, double limit_s = 3.0) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

TEST(MavlinkLink, FliesThePx4SequenceAndLeavesAModeThePersonTookAsItIs) {
  ScriptedPx4 px4;
  MavlinkOptions o;
  o.lateral_speed_mps = 2.0;
  o.forward_speed_mps = 1.5;
  auto link = make_mavlink_link(px4.url(), o);
  const LinkCheck check = link->connect(3.0);
  ASSERT_TRUE(check.command && check.telemetry && check.video) << check.missing;
  // connect() returns at the first answer; the emulator may still be reading the other requests
  EXPECT_TRUE(eventually([&] { return px4.companion_heartbeats() >= 1; }));
  EXPECT_TRUE(eventually([&] { return px4.requests_at_20_hz() >= 4; }))
      << px4.requests_at_20_hz();  // ATTITUDE, LOCAL_POSITION_NED, EXTENDED_SYS_STATE, SYS_STATUS

  const Telemetry t = link->telemetry();  // REP 103
  EXPECT_NEAR(t.yaw_rad, -std::numbers::pi / 2, 1e-6);
  EXPECT_NEAR(t.lateral_velocity_mps, -0.5, 1e-5);
  EXPECT_NEAR(t.altitude_m, 3.0, 1e-6);
  ASSERT_TRUE(t.battery_percent.has_value());
  EXPECT_EQ(*t.battery_percent, 76.0);
  EXPECT_FALSE(t.flying);

  link->takeoff();
  ASSERT_TRUE(eventually([&] { return link->telemetry().flying; })) << "never flying";
  EXPECT_EQ(px4.set_mode_requests(), 1);  // offboard, asked once, after the stream of setpoints
  link->move({.lateral = 0.5, .forward = 1.0});
  ASSERT_TRUE(eventually([&] { return px4.last_setpoint().vx > 0; }));
  const auto sp = px4.last_setpoint();
  EXPECT_EQ(sp.coordinate_frame, mav::mav_frame::body_ned);
  EXPECT_FLOAT_EQ(sp.vx, 1.5f);
  EXPECT_FLOAT_EQ(sp.vy, -1.0f);  // half the lateral speed, to the left: body y is + right
  EXPECT_FLOAT_EQ(sp.vz, 0.0f);

  px4.leave_offboard();  // the person's RC: position mode
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (int i = 0; i < 10; ++i) link->move({.lateral = 0.0, .forward = 1.0});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(px4.set_mode_requests(), 1);  // never asked for offboard again
  EXPECT_TRUE(link->telemetry().flying);  // still in the air: the person has it
}

TEST(MavlinkLink, TheLinkCheckNamesTheMissingAutopilotAndItsAddress) {
  VehicleUrl u;
  u.scheme = "px4";
  u.host = "127.0.0.1";
  u.command_port = free_port();
  u.state_port = free_port();
  u.video_port = free_port();
  auto link = make_mavlink_link(u, {});
  const LinkCheck check = link->connect(0.5);
  EXPECT_FALSE(check.command);
  EXPECT_NE(
      check.missing.find("no autopilot HEARTBEAT on UDP port " + std::to_string(u.state_port)),
      std::string::npos)
      << check.missing;
  EXPECT_NE(check.missing.find("127.0.0.1:" + std::to_string(u.command_port)), std::string::npos)
      << check.missing;
}

}  // namespace
}  // namespace forestpilot::drivers
