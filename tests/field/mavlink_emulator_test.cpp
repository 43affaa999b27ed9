// Tests the MAVLink autopilots' emulators (emulators/mavlink_server.cpp) from a raw MAVLink client
// on loopback, message by message: the PX4 and ArduPilot rules a companion computer must follow
// (arm before the takeoff, setpoints before offboard, guided before an ArduPilot takeoff), the
// offboard loss failsafe, the refused disarm in the air and the forced one; and the link's check
// naming the right scheme for the autopilot it finds, and a mavlink:// address flying either.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>
#include <vector>

#include "../dagger/test_worlds.hpp"
#include "../drivers/test_video.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/mavlink_protocol.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/drivers/vehicle_url.hpp"
#include "running_emulator.hpp"

namespace forestpilot {
namespace {

namespace mav = drivers::mavlink;
using testing::RunningEmulator;

// A companion computer speaking MAVLink by hand: it receives on the emulator's state port and
// sends to its command port.
class RawClient {
 public:
  explicit RawClient(const std::string& url) : url_(drivers::parse_vehicle_url(url)) {
    socket_ = drivers::UdpSocket::bind("127.0.0.1", url_.state_port);
  }

  template <class M>
  void send(const M& m) {
    header_.seq = static_cast<std::uint8_t>(header_.seq + 1);
    socket_.send_to({url_.host, url_.command_port}, mav::encode_frame(header_, m));
  }
  void heartbeat() {
    mav::Heartbeat h;
    h.type = mav::mav_type::onboard_controller;
    send(h);
  }
  mav::CommandLong command(std::uint16_t id, float p1 = 0, float p2 = 0) {
    mav::CommandLong c;
    c.command = id;
    c.param1 = p1;
    c.param2 = p2;
    c.target_system = 1;
    c.target_component = mav::mav_component::autopilot1;
    return c;
  }
  // Sends the command and returns its COMMAND_ACK's result (255: none within 2 s).
  std::uint8_t ask(const mav::CommandLong& c) {
    send(c);
    std::uint8_t result = 255;
    wait_for([&](const mav::Frame& f) {
      mav::CommandAck a;
      if (!mav::decode(f, a) || a.command != c.command) return false;
      result = a.result;
      return true;
    });
    return result;
  }
  // Reads frames until `done` holds for one (true) or `limit_s` passes (false), noting the last
  // status text. `tick`, when given, runs every 50 ms meanwhile (a stream of setpoints).
  bool wait_for(const std::function<bool(const mav::Frame&)>& done, double limit_s = 2.0,
                const std::function<void()>& tick = {}) {
    using clock = std::chrono::steady_clock;
    const auto until = clock::now() + std::chrono::duration<double>(limit_s);
    auto next_tick = clock::now();
    std::vector<std::uint8_t> buf(2048);
    while (clock::now() < until) {
      if (tick && clock::now() >= next_tick) {
        tick();
        next_tick += std::chrono::milliseconds(50);
      }
      const auto n = socket_.receive(buf, 0.02);
      if (!n) continue;
      std::span<const std::uint8_t> in(buf.data(), *n);
      mav::ParseResult r;
      bool hit = false;
      while (parser_.next(in, r)) hit = seen(r, done) || hit;
      while (parser_.flush(r)) hit = seen(r, done) || hit;
      if (hit) return true;
    }
    return false;
  }
  bool wait_for_heartbeat(const std::function<bool(const mav::Heartbeat&)>& done,
                          double limit_s = 3.0, const std::function<void()>& tick = {}) {
    return wait_for(
        [&](const mav::Frame& f) {
          mav::Heartbeat h;
          return mav::decode(f, h) && done(h);
        },
        limit_s, tick);
  }
  const std::string& last_text() const { return text_; }

 private:
  bool seen(const mav::ParseResult& r, const std::function<bool(const mav::Frame&)>& done) {
    if (r.event != mav::Event::frame) return false;
    if (mav::Statustext t; mav::decode(r.frame, t)) text_ = t.text_string();
    return done(r.frame);
  }

  drivers::VehicleUrl url_;
  drivers::UdpSocket socket_;
  mav::Header header_{.seq = 0, .sysid = 255, .compid = mav::mav_component::onboard_computer};
  mav::Parser parser_;
  std::string text_;
};

std::uint8_t main_mode(const mav::Heartbeat& h) {
  return mav::px4_main_mode_of(h.custom_mode);
}

struct Fixture {
  sim::World world = sim::World::from_yaml_string(testing::forest_yaml(0.002), 1);
};

TEST(MavlinkEmulator, Px4ArmsTakesOffAndEngagesOffboardOnlyUnderAStreamOfSetpoints) {
  Fixture f;
  RunningEmulator emu(f.world, "px4", {});
  RawClient c(emu.url());
  c.heartbeat();
  ASSERT_TRUE(c.wait_for_heartbeat([](const mav::Heartbeat& h) {
    return h.autopilot == mav::mav_autopilot::px4 && h.type == mav::mav_type::quadrotor &&
           !h.armed();
  }));
  const auto set_offboard =
      c.command(mav::mav_cmd::do_set_mode, mav::mav_mode_flag::custom_mode_enabled,
                mav::px4_main_mode::offboard);
  EXPECT_EQ(c.ask(set_offboard), mav::mav_result::temporarily_rejected);  // disarmed, no stream
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::nav_takeoff)), mav::mav_result::denied);  // disarmed
  EXPECT_NE(c.last_text().find("disarmed"), std::string::npos) << c.last_text();
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::component_arm_disarm, 1)), mav::mav_result::accepted);
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::nav_takeoff)), mav::mav_result::accepted);
  // in the air, the takeoff done: AUTO.LOITER
  ASSERT_TRUE(c.wait_for_heartbeat([](const mav::Heartbeat& h) {
    return h.armed() && main_mode(h) == mav::px4_main_mode::auto_ &&
           mav::px4_sub_mode_of(h.custom_mode) == mav::px4_auto_sub_mode::loiter;
  }));
  EXPECT_TRUE(testing::has_event(emu.summary(), "takeoff"));
  EXPECT_EQ(c.ask(set_offboard), mav::mav_result::temporarily_rejected);  // still no stream
  // 0.6 s of zero-velocity setpoints at 20 Hz, then offboard is accepted
  const auto hover = mav::velocity_body(1, 1, 0, 0, 0, 0);
  c.wait_for([](const mav::Frame&) { return false; }, 0.6, [&] { c.send(hover); });
  EXPECT_EQ(c.ask(set_offboard), mav::mav_result::accepted);
  ASSERT_TRUE(c.wait_for_heartbeat(
      [](const mav::Heartbeat& h) { return main_mode(h) == mav::px4_main_mode::offboard; }, 3.0,
      [&] { c.send(hover); }));
  // a disarm in the air is refused
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::component_arm_disarm, 0)), mav::mav_result::denied);
  // the stream stops: after COM_OF_LOSS_T (1 s) PX4 holds in AUTO.LOITER, and says so
  const auto stopped = std::chrono::steady_clock::now();
  ASSERT_TRUE(c.wait_for_heartbeat(
      [](const mav::Heartbeat& h) { return main_mode(h) == mav::px4_main_mode::auto_; }, 3.0));
  const double after_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - stopped).count();
  EXPECT_GT(after_s, 0.8);
  EXPECT_NE(c.last_text().find("offboard lost"), std::string::npos) << c.last_text();
  // the forced disarm is the kill: the motors stop in the air
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::component_arm_disarm, 0, mav::kForceArmDisarm)),
            mav::mav_result::accepted);
  EXPECT_TRUE(testing::summary_once_down(emu).emergency);
}

TEST(MavlinkEmulator, ArduPilotTakesOffOnlyInGuidedAndLandsOnCommand) {
  Fixture f;
  RunningEmulator emu(f.world, "ardupilot", {});
  RawClient c(emu.url());
  c.heartbeat();
  ASSERT_TRUE(c.wait_for_heartbeat(
      [](const mav::Heartbeat& h) { return h.autopilot == mav::mav_autopilot::ardupilotmega; }));
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::component_arm_disarm, 1)), mav::mav_result::accepted);
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::nav_takeoff)), mav::mav_result::denied);
  EXPECT_NE(c.last_text().find("GUIDED"), std::string::npos) << c.last_text();
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::do_set_mode, mav::mav_mode_flag::custom_mode_enabled,
                            mav::copter_mode::guided)),
            mav::mav_result::accepted);
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::nav_takeoff)), mav::mav_result::accepted);
  ASSERT_TRUE(c.wait_for([](const mav::Frame& fr) {
    mav::ExtendedSysState e;
    return mav::decode(fr, e) && e.landed_state == mav::mav_landed_state::in_air;
  }));
  EXPECT_EQ(c.ask(c.command(mav::mav_cmd::nav_land)), mav::mav_result::accepted);
  EXPECT_TRUE(testing::summary_once_down(emu).landed);
  EXPECT_FALSE(emu.summary().emergency);
}

// mavlink:// flies whichever autopilot answers, over UDP or over the flight controller's serial
// line (a pseudo-terminal here, the camera's RTP on UDP as a companion's): the three flights side
// by side, each with its own emulator.
TEST(MavlinkEmulator, AMavlinkAddressFliesEitherAutopilotOverUdpOrASerialLine) {
  Fixture f;
  RolloutOptions rollout;
  rollout.features = testing::small_features();
  struct Case {
    const char* kind;
    bool serial;
  };
  const Case cases[] = {{"px4", false}, {"ardupilot", false}, {"px4", true}};
  std::vector<std::thread> flights;
  for (const Case& c : cases)
    flights.emplace_back([&f, &rollout, c] {
      SCOPED_TRACE(std::string(c.kind) + (c.serial ? " over a serial line" : " over UDP"));
      emulators::EmulatorOptions o;
      o.serial = c.serial;
      RunningEmulator emu(f.world, c.kind, o);
      std::string url = emu.url();
      if (c.serial) {
        EXPECT_EQ(url.rfind("px4+serial:///dev/pts/", 0), 0u) << url;
      }
      url.replace(0, url.find(c.serial ? "+serial://" : "://"), "mavlink");
      RolloutSpec spec;
      spec.distance_m = 3.0;
      spec.pilot_name = "expert";
      const FlightResult r = fly_drone(testing::test_drone_options(f.world, url), spec, rollout);
      EXPECT_GE(r.distance_m, 3.0);
      EXPECT_EQ(r.failsafe, "");
      EXPECT_TRUE(testing::summary_once_down(emu).landed);
    });
  for (std::thread& t : flights) t.join();
}

// --camera replaces the autopilot's stream: the link check passes on the file's frames, and when
// the file ends the drone's lost-video failsafe lands it.
TEST(MavlinkEmulator, ACameraApartFromTheAutopilotFeedsTheLoopAndItsLossLands) {
  Fixture f;
  testing::TempDir dir("mavlink_camera");
  const std::string video = dir.path("companion.avi");
  ASSERT_TRUE(testing::write_test_video(video, 15, 10.0));
  RunningEmulator emu(f.world, "px4", {});
  DroneFlightOptions o = testing::test_drone_options(f.world, emu.url());
  o.camera = video + "?hfov=" + std::to_string(f.world.params().camera.hfov_deg);
  RolloutSpec spec;
  spec.distance_m = 50.0;
  spec.pilot_name = "expert";
  RolloutOptions rollout;
  rollout.features = testing::small_features();
  const FlightResult r = fly_drone(o, spec, rollout);
  EXPECT_LT(r.distance_m, 50.0);
  EXPECT_NE(r.failsafe.find("no video"), std::string::npos) << r.failsafe;
  EXPECT_TRUE(testing::summary_once_down(emu).landed);

  o.url = "tello://127.0.0.1";  // a drone that sends its own camera's video
  try {
    fly_drone(o, spec, rollout);
    ADD_FAILURE() << "a Tello flew with --camera";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sends its own camera's video"), std::string::npos)
        << e.what();
  }
}

TEST(MavlinkEmulator, ALinkToTheWrongAutopilotNamesTheRightScheme) {
  Fixture f;
  RunningEmulator emu(f.world, "ardupilot", {});
  std::string url = emu.url();
  url.replace(0, url.find("://"), "px4");  // the same ports, the other autopilot's scheme
  DroneFlightOptions o = testing::test_drone_options(f.world, url);
  o.drone.link_timeout_s = 1.5;
  RolloutSpec spec;
  spec.distance_m = 2.0;
  try {
    fly_drone(o, spec, RolloutOptions{});
    ADD_FAILURE() << "flew a px4:// address into ArduPilot";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is ArduPilot: use ardupilot://"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(testing::has_event(emu.summary(), "takeoff"));
}

}  // namespace
}  // namespace forestpilot
