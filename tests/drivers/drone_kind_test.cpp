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
  EXPECT_TRUE(drone_kind("tello").gains_valid({{"tello-lateral-percent", 100.0}}));
  const Validity low = drone_kind("tello").gains_valid({{"tello-lateral-percent", 0.0}});
  ASSERT_FALSE(low);
  EXPECT_EQ(low.invalid().field, "--tello-lateral-percent");
  EXPECT_EQ(low.message(), "--tello-lateral-percent must be in (0, 100]");
  EXPECT_EQ(drone_kind("ardrone2").gains_valid({{"ardrone2-lateral-tilt", 1.5}}).message(),
            "--ardrone2-lateral-tilt must be in (0, 1]");
  // another kind's gain is not this kind's business
  EXPECT_TRUE(drone_kind("tello").gains_valid({{"ardrone2-lateral-tilt", 7.0}}));
}

TEST(DroneKind, RegisteringAnIncompleteOrTakenKindIsAClearError) {
  fake_drone_kind();
  EXPECT_TRUE(has(error_of([] { register_drone_kind(fake_drone_description()); }),
                  "'fakecopter' is already registered"));
  DroneKind k = fake_drone_description();
  k.scheme = "fake2";
  k.make_link = nullptr;
  EXPECT_TRUE(has(error_of([&] { register_drone_kind(k); }), "make_link is empty"));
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
