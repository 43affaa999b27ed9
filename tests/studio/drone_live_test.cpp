// Tests the studio's live view on a drone: person_runner() around drone_runner(), through each
// emulator on loopback. The page's held takeover flies the drone and labels the frames; its
// emergency button cuts the motors.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "../dagger/test_worlds.hpp"
#include "../field/running_emulator.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/field/drone_flight.hpp"
#include "forestpilot/studio/teaching.hpp"
#include "studio_fixtures.hpp"

namespace forestpilot::studio {
namespace {

using testing::has_event;
using testing::RunningEmulator;
using Clock = std::chrono::steady_clock;

class DroneLive : public ::testing::TestWithParam<std::string> {
 protected:
  sim::World world = sim::World::from_yaml_string(testing::forest_yaml(0.002), 1);
  RolloutOptions rollout;
  DroneLive() { rollout.features = testing::small_features(); }
  drivers::PersonAtKeys person;
  LiveView live{&person};
  // The person's runner around the drone's: the page's takeover, land and emergency reach it.
  FlightRunner runner(const RunningEmulator& emu) {
    DroneFlightOptions o = testing::test_drone_options(world, emu.url());
    o.drone.person = &person;
    return person_runner(person, live, "alice", drone_runner(o));
  }
  RolloutSpec policy_spec(double distance_m) const {
    RolloutSpec s;
    s.iteration = 2;
    s.distance_m = distance_m;
    s.pilot = testing::constant_pilot(rollout.features.layout(), 0.0, "policy-1");
    s.pilot_name = "policy-1";
    return s;
  }
};

// The page: sends the person's input every 50 ms; `takeover` and `emergency` are read each time.
struct Page {
  LiveView& live;
  std::atomic<bool> takeover{false}, emergency{false}, stop{false};
  std::thread thread{[this] {
    while (!stop) {
      live.input(0.5, takeover, emergency, false);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }};
  explicit Page(LiveView& l) : live(l) {}
  ~Page() {
    stop = true;
    thread.join();
  }
};

TEST_P(DroneLive, ThePagesHeldTakeoverFliesTheDroneAndLabelsTheFrames) {
  RunningEmulator emu(world, GetParam(), {});
  Page page(live);
  std::thread person_at_page([&] {
    testing::wait_for_takeoff(emu);
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    page.takeover = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    page.takeover = false;
  });
  testing::TempDir dir("drone_live");
  const std::string db = dir.path("flight.db");
  Recorder rec(db, rollout.features.layout(), {});
  std::mutex mutex;
  const auto results = runner(emu)(world, {policy_spec(4.0)}, rollout, 1, {&rec, &mutex}, {});
  person_at_page.join();
  ASSERT_EQ(results.size(), 1u);
  EXPECT_TRUE(has_event(emu.summary(), "land"));
  SampleFilter f;
  f.label_source = "human";
  f.require_label = false;
  int taken = 0, labelled_otherwise = 0;
  RecordingReader(db).for_each_sample(f, [&](const Sample& s) {
    if (s.intervention) {
      ++taken;
      EXPECT_DOUBLE_EQ(s.label, 0.5);
      EXPECT_DOUBLE_EQ(s.command, 0.5);
    } else if (!std::isnan(s.label)) {
      ++labelled_otherwise;
    }
  });
  EXPECT_GE(taken, 5) << "about 1 s of takeover at 10 Hz";
  EXPECT_LE(taken, 15);
  EXPECT_EQ(labelled_otherwise, 0);
  EXPECT_EQ(results[0].interventions, taken);
}

TEST_P(DroneLive, ThePagesEmergencyButtonCutsTheMotors) {
  RunningEmulator emu(world, GetParam(), {});
  Page page(live);
  std::thread person_at_page([&] {
    testing::wait_for_takeoff(emu);
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    page.emergency = true;
  });
  const auto start = Clock::now();
  EXPECT_THROW(runner(emu)(world, {policy_spec(40.0)}, rollout, 1, {}, {}), Error);
  person_at_page.join();
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(7)) << "the flight went on";
  EXPECT_TRUE(has_event(emu.summary(), "emergency"));
}

INSTANTIATE_TEST_SUITE_P(BothDrones, DroneLive, ::testing::Values("tello", "ardrone2"),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           return std::string(p.param == "tello" ? "Tello" : "ArDrone2");
                         });

}  // namespace
}  // namespace forestpilot::studio
