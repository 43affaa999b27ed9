// Tests src/forestpilot/field/drone_flight.cpp end to end: the drivers against the emulators over
// loopback, every failsafe with its fault injected, the link check, the keys, and recordings.
#include "forestpilot/field/drone_flight.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "../dagger/test_worlds.hpp"
#include "../drivers/test_ports.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/emulators/emulator.hpp"
#include "forestpilot/pilots/baselines.hpp"
#include "running_emulator.hpp"

namespace forestpilot {
namespace {

using emulators::Emulator;
using emulators::EmulatorFault;
using emulators::EmulatorOptions;
using emulators::EmulatorSummary;
using testing::has_event;
using testing::hover_to_land_s;
using testing::RunningEmulator;
using testing::summary_once_down;
using testing::TempDir;
using testing::wait_for_flight;

using testing::free_port;

EmulatorOptions with_fault(const std::string& fault) {
  EmulatorOptions o;
  o.faults.push_back(emulators::parse_fault(fault));
  return o;
}

EmulatorOptions with_battery(double percent, double drain_per_s) {
  EmulatorOptions o;
  o.battery_percent = percent;
  o.battery_drain_per_s = drain_per_s;
  return o;
}

// The person's terminal: keys written into a pipe the drone reads, once the emulator saw the
// takeoff.
class Keyboard {
 public:
  explicit Keyboard(DroneFlightOptions& o) {
    EXPECT_EQ(::pipe(fds_), 0);
    o.drone.key_fd = fds_[0];
    o.drone.person = &person_;
  }
  ~Keyboard() {
    join();
    ::close(fds_[0]);
    ::close(fds_[1]);
  }
  // Types `keys` gap_ms apart, from 0.5 s after the drone began to fly forward.
  void type_once_flying(const RunningEmulator& emu, std::vector<std::string> keys, int gap_ms) {
    thread_ = std::thread([this, &emu, keys = std::move(keys), gap_ms] {
      wait_for_flight(emu);
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      for (const auto& k : keys) {
        EXPECT_EQ(::write(fds_[1], k.data(), k.size()), static_cast<ssize_t>(k.size()));
        std::this_thread::sleep_for(std::chrono::milliseconds(gap_ms));
      }
    });
  }
  void join() {
    if (thread_.joinable()) thread_.join();
  }

 private:
  int fds_[2] = {-1, -1};
  drivers::PersonAtKeys person_;
  std::thread thread_;
};

// The small test forest (160x120 camera, 10 Hz), its features.
struct Fixture {
  sim::World world = sim::World::from_yaml_string(testing::forest_yaml(0.002), 1);
  RolloutOptions rollout;
  Fixture() { rollout.features = testing::small_features(); }
  DroneFlightOptions drone(const std::string& url) const {
    return testing::test_drone_options(world, url);
  }
  RolloutSpec spec(double distance_m, PilotFactory pilot = {}) const {
    RolloutSpec s;
    s.distance_m = distance_m;
    s.pilot = std::move(pilot);
    s.pilot_name = s.pilot ? "test-pilot" : "expert";
    return s;
  }
};

// A pilot that misbehaves at step `at`: sleeps `sleep_s`, or throws.
class FaultyPilot : public Pilot {
 public:
  FaultyPilot(int at, double sleep_s, bool throws) : at_(at), sleep_s_(sleep_s), throws_(throws) {}
  double decide(const PilotInput&) override {
    if (++step_ == at_) {
      if (throws_) throw std::runtime_error("the pilot failed");
      std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s_));
    }
    return 0.0;
  }
  std::string name() const override { return "faulty"; }

 private:
  int at_, step_ = 0;
  double sleep_s_;
  bool throws_;
};

PilotFactory faulty(int at, double sleep_s, bool throws) {
  return [=](const PilotContext&) { return std::make_unique<FaultyPilot>(at, sleep_s, throws); };
}

class DroneFlight : public ::testing::TestWithParam<std::string> {};

// Which endings are a failsafe's: a land or an emergency for a reason other than the stop asked
// for (the flight's end, Ctrl-C, SIGTERM, the land key), before the distance when it is known.
TEST(FailsafeEnding, IsALandingOrEmergencyThatWasNotAskedForBeforeTheDistance) {
  drivers::DroneStats s;
  EXPECT_EQ(failsafe_ending(s, 3.0, 100.0), "");  // still flying (the time limit ended it)
  s.final_action = drivers::FailsafeAction::hover;
  s.failsafe_reason = "no video for 0.60 s (limit 0.50 s): hovering";
  EXPECT_EQ(failsafe_ending(s, 3.0, 100.0), "");  // a hover does not end a flight
  s.final_action = drivers::FailsafeAction::land;
  s.failsafe_reason = "no video for 2.01 s (limit 2.00 s): landing";
  EXPECT_EQ(failsafe_ending(s, 3.0, 100.0), s.failsafe_reason);
  EXPECT_EQ(failsafe_ending(s, 3.0, 0.0), s.failsafe_reason);  // a real drone: no distance
  EXPECT_EQ(failsafe_ending(s, 100.2, 100.0), "");             // after the distance
  s.failsafe_reason = "stop requested: landing";
  EXPECT_EQ(failsafe_ending(s, 3.0, 100.0), "");
  s.final_action = drivers::FailsafeAction::emergency;
  s.failsafe_reason = "the emergency key: motors cut";
  EXPECT_EQ(failsafe_ending(s, 3.0, 100.0), s.failsafe_reason);
}

TEST_P(DroneFlight, TheEmulatorsExpertFliesAndLandsAtTheDistance) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  const FlightResult r = fly_drone(f.drone(emu.url()), f.spec(4.0), f.rollout);
  EXPECT_GE(r.distance_m, 4.0);
  EXPECT_LT(r.distance_m, 6.0);
  EXPECT_GT(r.steps, 20);
  EXPECT_EQ(r.failsafe, "");  // landed at its distance, as asked
  const auto s = summary_once_down(emu);
  EXPECT_TRUE(has_event(s, "takeoff"));
  EXPECT_TRUE(s.landed);
  // the command thread's resends at the link's period (100 ms for the Tello: the control rate;
  // 30 ms for the AR.Drone, 50 ms for the MAVLink autopilots)
  const double period_s =
      drivers::make_drone_link(drivers::parse_vehicle_url(emu.url()))->command_period_s();
  const double per_step = static_cast<double>(s.motion_commands) / static_cast<double>(r.steps);
  EXPECT_NEAR(per_step, 0.1 / period_s, 0.3 * 0.1 / period_s);
  EXPECT_NEAR(s.distance_m, r.distance_m, 0.5);
}

TEST_P(DroneFlight, NoTakeoffUntilTheLinkCheckPassesAndTheErrorNamesWhatIsMissing) {
  Fixture f;
  {
    RunningEmulator emu(f.world, GetParam(), with_fault("video@always"));
    try {
      fly_drone(f.drone(emu.url()), f.spec(4.0), f.rollout);
      ADD_FAILURE() << "flew without video";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("no decoded video frame"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("Nothing took off"), std::string::npos);
    }
    EXPECT_FALSE(has_event(emu.summary(), "takeoff"));
  }
  {
    RunningEmulator emu(f.world, GetParam(), with_fault("telemetry@always"));
    try {
      fly_drone(f.drone(emu.url()), f.spec(4.0), f.rollout);
      ADD_FAILURE() << "flew without telemetry";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("no telemetry"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(has_event(emu.summary(), "takeoff"));
  }
}

TEST_P(DroneFlight, AnUnreachableDroneIsAClearError) {
  Fixture f;
  const std::string scheme = GetParam();
  const std::string url = scheme + "://127.0.0.1:" + std::to_string(free_port()) +
                          "?state=" + std::to_string(free_port()) +
                          "&video=" + std::to_string(free_port()) +
                          "&truth=" + std::to_string(free_port());
  DroneFlightOptions o = f.drone(url);
  o.drone.link_timeout_s = 1.0;
  try {
    fly_drone(o, f.spec(4.0), f.rollout);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("link check failed"), std::string::npos) << e.what();
  }
}

TEST_P(DroneFlight, AStalledControlLoopHoversThenFliesOn) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  const FlightResult r =
      fly_drone(f.drone(emu.url()), f.spec(5.0, faulty(15, 0.6, false)), f.rollout);
  EXPECT_GE(r.distance_m, 5.0);
  const auto s = emu.summary();
  EXPECT_TRUE(has_event(s, "hover"));  // while the pilot slept
  EXPECT_TRUE(has_event(s, "fly"));    // and on again after it
  EXPECT_GT(s.hover_commands, 0);
  EXPECT_TRUE(s.landed);
}

TEST_P(DroneFlight, AHungControlLoopHoversThenLands) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  const FlightResult r =
      fly_drone(f.drone(emu.url()), f.spec(100.0, faulty(15, 3.0, false)), f.rollout);
  EXPECT_LT(r.distance_m, 3.0);  // landed while the pilot hung, long before the distance
  EXPECT_NE(r.failsafe.find("control loop silent"), std::string::npos) << r.failsafe;
  const auto s = summary_once_down(emu);
  EXPECT_TRUE(s.landed);
  EXPECT_NEAR(hover_to_land_s(s), 1.75, 0.45);  // hover at 0.25 s of silence, land at 2 s
}

TEST_P(DroneFlight, LostVideoHoversAtHalfASecondAndLandsAtTwo) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), with_fault("video@1.5+inf"));
  const auto t0 = std::chrono::steady_clock::now();
  const FlightResult r = fly_drone(f.drone(emu.url()), f.spec(100.0), f.rollout);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(r.distance_m, 3.0);
  EXPECT_LT(seconds, 7.0);  // landed, long before the 8 s limit and the distance
  EXPECT_NE(r.failsafe.find("no video"), std::string::npos) << r.failsafe;
  const auto s = summary_once_down(emu);
  EXPECT_TRUE(has_event(s, "hover"));
  EXPECT_TRUE(s.landed);
  EXPECT_NEAR(hover_to_land_s(s), 1.5, 0.45);  // 2 s after the loss, hovering from 0.5 s
}

TEST_P(DroneFlight, TelemetryLostForASecondHoversAndRecovers) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), with_fault("telemetry@1.5+1"));
  const FlightResult r = fly_drone(f.drone(emu.url()), f.spec(5.0), f.rollout);
  EXPECT_GE(r.distance_m, 5.0);  // flew on after the outage
  EXPECT_EQ(r.failsafe, "");
  const auto s = emu.summary();
  EXPECT_TRUE(has_event(s, "hover"));
  EXPECT_TRUE(has_event(s, "fly"));
}

TEST_P(DroneFlight, AStalledLinkHoversAndFliesOnWhenItComesBack) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(),
                      with_fault("stall@1.5+1"));  // no video, telemetry, replies
  const FlightResult r = fly_drone(f.drone(emu.url()), f.spec(5.0), f.rollout);
  EXPECT_GE(r.distance_m, 5.0);
  const auto s = emu.summary();
  EXPECT_TRUE(has_event(s, "hover"));
  EXPECT_TRUE(has_event(s, "fly"));
  EXPECT_TRUE(s.landed);
}

// Seconds the emulated drone hovered: from each "hover" to the next fly, land or emergency.
double hovered_s(const EmulatorSummary& s) {
  double total = 0.0;
  for (std::size_t i = 0; i < s.events.size(); ++i) {
    if (s.events[i].what != "hover") continue;
    for (std::size_t j = i + 1; j < s.events.size(); ++j)
      if (s.events[j].what == "fly" || s.events[j].what == "land" ||
          s.events[j].what == "emergency") {
        total += s.events[j].time_s - s.events[i].time_s;
        break;
      }
  }
  return total;
}

TEST_P(DroneFlight, ADelayedLinkStillFlies) {
  Fixture f;
  EmulatorOptions o;
  o.delay_s = 0.15;  // every frame and telemetry packet 150 ms late
  RunningEmulator emu(f.world, GetParam(), o);
  const FlightResult r = fly_drone(f.drone(emu.url()), f.spec(4.0), f.rollout);
  EXPECT_GE(r.distance_m, 4.0);
  EXPECT_EQ(r.failsafe, "");
  // late, but never taken for a lost link: at most the one brief hover of a control loop that a
  // loaded machine (the sanitizer run) stalled for a quarter second
  EXPECT_LT(hovered_s(emu.summary()), 0.3);
}

TEST_P(DroneFlight, LowBatteryLands) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), with_battery(17, 2));
  DroneFlightOptions o = f.drone(emu.url());
  o.drone.failsafe.battery_land_percent = 15;
  const FlightResult r = fly_drone(o, f.spec(100.0), f.rollout);
  EXPECT_LT(r.flight_time_s, 3.0);
  EXPECT_NE(r.failsafe.find("battery"), std::string::npos) << r.failsafe;
  EXPECT_TRUE(summary_once_down(emu).landed);
}

TEST_P(DroneFlight, AnExceptionLandsTheDroneAndPropagates) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  EXPECT_THROW(fly_drone(f.drone(emu.url()), f.spec(100.0, faulty(10, 0, true)), f.rollout),
               std::runtime_error);
  EXPECT_TRUE(summary_once_down(emu).landed);
}

TEST_P(DroneFlight, AStopRequestLands) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  std::atomic<bool> stop{false};
  DroneFlightOptions o = f.drone(emu.url());
  o.drone.stop = &stop;
  std::thread signal([&] {
    wait_for_flight(emu);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    stop = true;  // what SIGINT and SIGTERM do (apps/vehicle_args.cpp)
  });
  FlightResult r;
  try {
    r = fly_drone(o, f.spec(100.0), f.rollout);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  signal.join();
  EXPECT_LT(r.flight_time_s, 3.0);  // the stop 0.5 s into the flight, then the landing
  EXPECT_EQ(r.failsafe, "");        // landed as asked: not a failsafe's ending
  EXPECT_TRUE(summary_once_down(emu).landed);
}

TEST_P(DroneFlight, GarbageOnTheLinkDoesNotStopTheFlight) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), with_fault("garbage@always"));
  const FlightResult r = fly_drone(f.drone(emu.url()), f.spec(4.0), f.rollout);
  EXPECT_GE(r.distance_m, 4.0);
}

TEST_P(DroneFlight, TheTakeoverKeyFliesThePersonsCommandAndRecordsItAsTheLabel) {
  Fixture f;
  TempDir dir("takeover");
  RunningEmulator emu(f.world, GetParam(), {});
  DroneFlightOptions o = f.drone(emu.url());
  Keyboard keyboard(o);
  // take over, the left arrow held (the terminal's repeat), control back
  std::vector<std::string> keys = {"t"};
  for (int i = 0; i < 10; ++i) keys.push_back("\x1b[D");
  keys.push_back("t");
  keyboard.type_once_flying(emu, keys, 100);
  RolloutOptions ro = f.rollout;
  ro.label = false;  // no simulated expert: the person's takeovers are the only labels
  ro.safety_takeover = false;
  const std::string db = dir.path("takeover.db");
  {
    Recorder recorder(db, ro.features.layout(), {"drone", 1, CameraSpec{160, 120, 10, 93}},
                      RecorderOptions{});
    std::mutex mutex;
    FlightResult r;
    try {
      r = fly_drone(o, f.spec(100.0, baseline_pilot_factory("straight")), ro, {&recorder, &mutex});
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
    keyboard.join();
    EXPECT_GT(r.interventions, 5);
  }
  RecordingReader reader(db);
  const LabelCoverage c = reader.label_coverage("human");
  EXPECT_GT(c.labelled, 5);
  EXPECT_LT(c.labelled, c.frames);  // frames the person did not fly stay unlabelled
}

TEST_P(DroneFlight, TheEmergencyKeyCutsTheMotors) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  DroneFlightOptions o = f.drone(emu.url());
  Keyboard keyboard(o);
  keyboard.type_once_flying(emu, {"e"}, 0);
  FlightResult r;
  try {
    r = fly_drone(o, f.spec(100.0), f.rollout);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  keyboard.join();
  EXPECT_LT(r.flight_time_s, 2.0);
  EXPECT_NE(r.failsafe.find("the emergency key"), std::string::npos) << r.failsafe;
  EXPECT_TRUE(summary_once_down(emu).emergency);
  // the AR.Drone's emergency bit toggles: resending it must not bring the motors back (something
  // that must not happen: the emulator gets 300 ms to handle whatever the driver sent last)
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(has_event(emu.summary(), "emergency-reset"));
  // and no takeoff after the emergency key, until the program restarts
  RolloutSpec again = f.spec(5.0);
  EXPECT_THROW(fly_drone(o, again, f.rollout), Error);
}

TEST_P(DroneFlight, TheLandKeyLands) {
  Fixture f;
  RunningEmulator emu(f.world, GetParam(), {});
  DroneFlightOptions o = f.drone(emu.url());
  Keyboard keyboard(o);
  keyboard.type_once_flying(emu, {"l"}, 0);
  FlightResult r;
  try {
    r = fly_drone(o, f.spec(100.0), f.rollout);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  keyboard.join();
  EXPECT_LT(r.flight_time_s, 2.0);
  EXPECT_TRUE(summary_once_down(emu).landed);
  EXPECT_FALSE(emu.summary().emergency);
}

// Every failsafe through every emulator: each drone's own protocol, watchdogs and video.
INSTANTIATE_TEST_SUITE_P(EveryDrone, DroneFlight,
                         ::testing::Values("tello", "ardrone2", "px4", "ardupilot"),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           if (p.param == "tello") return std::string("Tello");
                           if (p.param == "ardrone2") return std::string("ArDrone2");
                           if (p.param == "px4") return std::string("Px4");
                           return std::string("ArduPilot");
                         });

}  // namespace
}  // namespace forestpilot
