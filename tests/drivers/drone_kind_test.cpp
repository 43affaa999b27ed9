// Tests src/forestpilot/drivers/drone_kind.cpp: the drone registry, with the shipped kinds and a
// kind registered by the test (fake_drone.hpp) that nothing in src/ names.
#include "forestpilot/drivers/drone_kind.hpp"

#include <gtest/gtest.h>

#include <functional>

#include "fake_drone.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/drone_vehicle.hpp"

namespace forestpilot::drivers {
namespace {

using testing::fake_drone_description;
using testing::fake_drone_kind;
using testing::fake_drone_log;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

bool has(const std::string& text, const std::string& piece) {
  return text.find(piece) != std::string::npos;
}

TEST(DroneKind, TheShippedKindsAreRegisteredWithTheirDocumentedDefaults) {
  const DroneKind& tello = drone_kind("tello");
  EXPECT_EQ(tello.title, "Tello");
  EXPECT_EQ(tello.default_host, "192.168.10.1");
  EXPECT_EQ(tello.command_port, 8889);
  EXPECT_EQ(tello.camera.width, 960);
  EXPECT_DOUBLE_EQ(tello.camera.hfov_deg, 82.6);
  EXPECT_DOUBLE_EQ(tello.gain({}, "lateral-percent"), 50.0);
  EXPECT_DOUBLE_EQ(tello.gain({{"tello-lateral-percent", 40.0}}, "lateral-percent"), 40.0);
  const DroneKind& ardrone = drone_kind("ardrone2");
  EXPECT_EQ(ardrone.video_port, 5555);
  EXPECT_DOUBLE_EQ(ardrone.camera.hfov_deg, 92.0);
  EXPECT_DOUBLE_EQ(ardrone.gain({{"tello-lateral-percent", 40.0}}, "lateral-tilt"), 0.3);
  EXPECT_EQ(find_drone_kind("sim"), nullptr);
  EXPECT_EQ(find_drone_kind("bebop"), nullptr);
}

TEST(DroneKind, GainsOutOfRangeNameTheOption) {
  std::string error;
  EXPECT_TRUE(drone_kind("tello").gains_valid({{"tello-lateral-percent", 100.0}}, &error));
  EXPECT_FALSE(drone_kind("tello").gains_valid({{"tello-lateral-percent", 0.0}}, &error));
  EXPECT_EQ(error, "--tello-lateral-percent must be in (0, 100]");
  EXPECT_FALSE(drone_kind("ardrone2").gains_valid({{"ardrone2-lateral-tilt", 1.5}}, &error));
  EXPECT_EQ(error, "--ardrone2-lateral-tilt must be in (0, 1]");
  // another kind's gain is not this kind's business
  EXPECT_TRUE(drone_kind("tello").gains_valid({{"ardrone2-lateral-tilt", 7.0}}, &error));
}

TEST(DroneKind, AKindRegisteredByTheTestParsesWithItsDefaultsAndOverrides) {
  fake_drone_kind();
  const VehicleUrl d = parse_vehicle_url("fakecopter://10.9.9.9");
  EXPECT_EQ(d.scheme, "fakecopter");
  EXPECT_EQ(d.host, "10.9.9.9");
  EXPECT_EQ(d.command_port, 7001);
  EXPECT_EQ(d.state_port, 7002);
  EXPECT_EQ(d.video_port, 7003);
  const VehicleUrl u =
      parse_vehicle_url("fakecopter://127.0.0.1:9000?state=9001&video=9002&truth=9003&hfov=80");
  EXPECT_EQ(u.command_port, 9000);
  EXPECT_EQ(u.state_port, 9001);
  EXPECT_EQ(u.video_port, 9002);
  EXPECT_EQ(u.truth_port, 9003);
  EXPECT_EQ(u.str(), "fakecopter://127.0.0.1:9000?state=9001&video=9002&truth=9003&hfov=80");
  EXPECT_TRUE(is_drone_url(u.str()));
}

TEST(DroneKind, AKindRegisteredByTheTestIsListedInHelpAndErrors) {
  fake_drone_kind();
  EXPECT_EQ(drone_scheme_list(), "ardrone2, fakecopter or tello");
  const std::string unknown = error_of([] { parse_vehicle_url("bebop://1.2.3.4"); });
  EXPECT_TRUE(has(unknown, "unknown drone 'bebop'; use ardrone2, fakecopter or tello")) << unknown;
  EXPECT_TRUE(has(unknown, "fakecopter://10.1.2.3")) << unknown;  // in the examples
  EXPECT_TRUE(has(error_of([] { drone_kind("bebop"); }), "ardrone2, fakecopter or tello"));
  const std::string help = vehicle_option_help();
  EXPECT_TRUE(has(help, "sim (the embedded simulator)")) << help;
  EXPECT_TRUE(has(help, "fakecopter://HOST (a drone of the tests")) << help;
  EXPECT_TRUE(has(help, "tello://HOST (Ryze/DJI Tello")) << help;
  EXPECT_TRUE(has(help, "HOST:CMD?state=P&video=P&truth=P")) << help;
}

TEST(DroneKind, AKindRegisteredByTheTestMakesItsLinkAndFliesAsADroneVehicle) {
  fake_drone_kind();
  fake_drone_log().clear();
  const VehicleUrl url = parse_vehicle_url("fakecopter://10.9.9.9?rate=10");
  DroneOptions o;
  o.width = 160;
  o.height = 120;
  o.rate_hz = url.rate_hz;
  o.link_timeout_s = 1.0;
  o.takeoff_timeout_s = 1.0;
  DroneVehicle drone(make_drone_link(url, {{"fakecopter-lateral-scale", 1.5}}), o);
  EXPECT_EQ(drone.name(), "Fake copter at 10.9.9.9:7001");
  EXPECT_EQ(drone.camera().width, 160);
  EXPECT_DOUBLE_EQ(drone.camera().hfov_deg, 70.0);  // the kind's camera
  drone.connect();
  drone.takeoff();
  Observation obs;
  ASSERT_TRUE(drone.next_observation(obs));
  EXPECT_EQ(obs.frame.cols, 160);
  drone.send_command(0.5);
  ASSERT_TRUE(drone.next_observation(obs));
  ASSERT_TRUE(drone.next_observation(obs));
  drone.land();
  testing::FakeDroneLog& log = fake_drone_log();
  std::lock_guard lock(log.mutex);
  EXPECT_EQ(log.hosts, std::vector<std::string>{"10.9.9.9"});
  EXPECT_EQ(log.gains, std::vector<double>{1.5});
  EXPECT_EQ(log.connects, 1);
  EXPECT_EQ(log.takeoffs, 1);
  EXPECT_GE(log.lands, 1);
  // the command went through the kind's gain
  EXPECT_NE(std::find(log.lateral_inputs.begin(), log.lateral_inputs.end(), 0.75),
            log.lateral_inputs.end());
}

TEST(DroneKind, RegisteringAnIncompleteOrTakenKindIsAClearError) {
  fake_drone_kind();
  EXPECT_TRUE(has(error_of([] { register_drone_kind(fake_drone_description()); }),
                  "'fakecopter' is already registered"));
  DroneKind k = fake_drone_description();
  k.scheme = "fake2";
  k.make_link = nullptr;
  EXPECT_TRUE(has(error_of([&] { register_drone_kind(k); }), "no make_link"));
  k = fake_drone_description();
  k.scheme = "Fake";
  EXPECT_TRUE(has(error_of([&] { register_drone_kind(k); }), "lowercase"));
  k = fake_drone_description();
  k.scheme = "fake3";
  k.gains[0].default_value = 3.0;
  EXPECT_TRUE(has(error_of([&] { register_drone_kind(k); }), "out of its range"));
  EXPECT_EQ(find_drone_kind("fake2"), nullptr);
  EXPECT_EQ(find_drone_kind("fake3"), nullptr);
}

}  // namespace
}  // namespace forestpilot::drivers
