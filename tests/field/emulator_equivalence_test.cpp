// Tests that the drivers and the emulators change nothing of a flight but the link: a policy
// trained in the simulator flies a park test line through each emulator, the Tello's, the
// AR.Drone's and PX4's (H.264 video over UDP, TCP or RTP; navdata, state strings or MAVLink
// telemetry; commands over loopback UDP; real time) with the same metrics as the simulator
// flies it directly. At full scale (scripts/measure.sh) 200 m, as the drivers issue asks; in the
// test command 60 m, and 30 m under the sanitizers.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "../dagger/test_worlds.hpp"
#include "../drivers/test_ports.hpp"
#include "../support/test_scale.hpp"
#include "forestpilot/core/rng.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/emulators/emulator.hpp"
#include "forestpilot/eval/evaluate.hpp"
#include "forestpilot/field/drone_flight.hpp"
#include "forestpilot/learning/learner.hpp"

namespace forestpilot {
namespace {

// DAgger's distance per iteration for the policy, and the test line's length (m)
const double kTrainM = testing::by_scale(60.0, 150.0, 150.0);
const double kTestM = testing::by_scale(30.0, 60.0, 200.0);

using testing::free_port;

// Two-sided exact test of equal Poisson rates over equal distances: given a + b collisions, a is
// Binomial(a + b, 1/2). Returns the p-value.
double equal_rate_p(int a, int b) {
  const int n = a + b;
  if (n == 0) return 1.0;
  const int k = std::min(a, b);
  double tail = 0.0;
  for (int i = 0; i <= k; ++i)
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) -
                     n * std::log(2.0));
  return std::min(1.0, 2.0 * tail);
}

TEST(EmulatorEquivalence, EqualRatesTestRejectsOnlyRealDifferences) {
  EXPECT_DOUBLE_EQ(equal_rate_p(0, 0), 1.0);
  EXPECT_GT(equal_rate_p(3, 5), 0.5);
  EXPECT_LT(equal_rate_p(0, 12), 0.001);
}

struct DroneRun {
  FlightResult result;
  emulators::EmulatorSummary emulator;
  std::string error;
};

// Flies `policy` on `line` through an emulator of `kind` serving `world`.
DroneRun fly_through(const sim::World& world, const std::string& kind, const RolloutSpec& line,
                     const RolloutOptions& rollout) {
  emulators::EmulatorOptions o;
  o.port = free_port();
  o.state_port = free_port();
  o.video_port = free_port();
  o.truth_port = free_port();
  // the simulated drone of evaluate()'s rollout on this line (dagger/rollout.cpp)
  o.start_x_m = line.start_x_m;
  o.start_y_m = line.start_y_m;
  o.vehicle_seed = derive_seed(line.seed, "vehicle");
  o.expert_seed = derive_seed(line.seed, "expert");
  emulators::Emulator emulator(world, kind, o);
  std::atomic<bool> stop{false};
  std::thread serve([&] { emulator.run(stop); });
  DroneRun run;
  try {
    DroneFlightOptions d;
    d.url = emulator.url();
    d.drone.width = world.params().camera.width;
    d.drone.height = world.params().camera.height;
    run.result = fly_drone(d, line, rollout);
  } catch (const std::exception& e) {
    run.error = e.what();
  }
  // the landing reaches the emulator (at most 3 s) before it stops
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (!emulator.summary().landed && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  stop = true;
  serve.join();
  run.emulator = emulator.summary();
  return run;
}

TEST(EmulatorEquivalence, APolicyTrainedInTheSimulatorFliesAParkLineThroughEachEmulatorAsDirectly) {
  testing::TempDir dir("equivalence");
  // a policy trained in the simulator: DAgger, two iterations in park
  DaggerOptions dagger;
  dagger.world = "park";
  dagger.iterations = 2;
  dagger.distance_per_iteration_m = kTrainM;
  dagger.flights_per_iteration = 2;
  dagger.out_dir = dir.path("run");
  dagger.recording.frames = FrameEncoding::none;
  // at the ridge strength the search on held-out flights chooses for this run's first iteration
  // (0.75; `forestpilot dagger --world park --iterations 2 --distance-per-iteration 150
  // --flights 2` logs it): the search would be most of the test's CPU time
  TrainerOptions ridge;
  ridge.lambda = 0.75;
  dagger.learner = std::make_shared<RidgeLearner>(ridge);
  const DaggerSummary trained = run_dagger(dagger);
  const PilotFactory policy =
      policy_pilot_factory(load_policy(trained.best_model_path), false, "policy");

  // directly in the simulator, on test line 1
  const sim::World world = sim::World::load("park", 1);
  EvaluationOptions eo;
  eo.seeds = {1};
  eo.distance_m = kTestM;
  eo.threads = 1;
  const EvaluationResult direct = evaluate(world, policy, "policy", eo);
  ASSERT_EQ(direct.flights.size(), 1u);
  const FlightResult& sim_flight = direct.flights.front();

  // the same line through each emulator, all at once (side by side on their own ports)
  RolloutSpec line = test_flights(world, eo).front();
  line.pilot = policy;
  line.pilot_name = "policy";
  line.max_time_s = 3.0 * kTestM / world.params().vehicle.forward_speed_mps + 10.0;
  RolloutOptions rollout;  // the default features, the expert's labels, as evaluate's
  struct Drone {
    const char* scheme;
    const char* name;
    DroneRun run;
  };
  Drone drones[] = {{"tello", "Tello", {}}, {"ardrone2", "AR.Drone 2.0", {}}, {"px4", "PX4", {}}};
  std::vector<std::thread> flights;
  for (Drone& d : drones)
    flights.emplace_back([&] { d.run = fly_through(world, d.scheme, line, rollout); });
  for (std::thread& f : flights) f.join();

  const int sim_collisions = static_cast<int>(sim_flight.collisions.size());
  for (const Drone& d : drones) {
    const DroneRun* run = &d.run;
    const char* name = d.name;
    ASSERT_TRUE(run->error.empty()) << name << ": " << run->error;
    const FlightResult& r = run->result;
    const int collisions = static_cast<int>(r.collisions.size());
    RecordProperty(std::string(name) + "_collisions", collisions);
    std::printf(
        "%s: %.1f m, %d collisions, imitation %.4f; simulator: %.1f m, %d collisions, "
        "imitation %.4f\n",
        name, r.distance_m, collisions, r.imitation_mse(), sim_flight.distance_m, sim_collisions,
        sim_flight.imitation_mse());
    // the whole line, as in the simulator
    EXPECT_GE(r.distance_m, kTestM) << name;
    EXPECT_GE(sim_flight.distance_m, kTestM - 1.0);
    // the emulator's own count agrees with what the driver received
    EXPECT_EQ(run->emulator.collisions, collisions) << name;
    // collisions per metre: no significant difference (exact test at 1%)
    EXPECT_GT(equal_rate_p(collisions, sim_collisions), 0.01)
        << name << ": " << collisions << " collisions against " << sim_collisions << " directly";
#ifndef FORESTPILOT_SANITIZED
    // the policy agrees with the expert as well through the link as directly (optimized builds:
    // under the sanitizers the real-time loop misses frames and commands go stale, which raises
    // the imitation loss through the link while the flight itself stays the same)
    EXPECT_LT(r.imitation_mse(), 2.0 * sim_flight.imitation_mse() + 0.01) << name;
#endif
    EXPECT_GT(r.labelled, static_cast<std::int64_t>(5 * kTestM));
  }
}

}  // namespace
}  // namespace forestpilot
