// Tests field/drone_flight.cpp's drone_runner(): DAgger's collect stage and its validation flown
// on a drone (an emulator), iteration 1 by the emulator's expert, iteration 2 by policy 1.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "../dagger/test_worlds.hpp"
#include "../drivers/test_ports.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/drivers/net.hpp"
#include "forestpilot/emulators/emulator.hpp"
#include "forestpilot/field/drone_flight.hpp"

namespace forestpilot {
namespace {

using testing::free_port;

TEST(DroneDagger, IterationsAreFlownOnTheDroneAndThePoliciesCarryItsCamera) {
  testing::TempDir dir("drone_dagger");
  const std::string yaml = dir.path("forest.yaml");
  testing::write_text(yaml, testing::forest_yaml(0.002));
  const sim::World world = sim::World::load(yaml, 1);

  emulators::EmulatorOptions eo;
  eo.port = free_port();
  eo.state_port = free_port();
  eo.video_port = free_port();
  eo.truth_port = free_port();
  emulators::Emulator emulator(world, "tello", eo);
  std::atomic<bool> stop{false};
  std::thread serve([&] { emulator.run(stop); });

  DroneFlightOptions drone;
  drone.url = emulator.url();
  drone.drone.width = world.params().camera.width;
  drone.drone.height = world.params().camera.height;
  DaggerOptions o;
  o.world = yaml;
  o.iterations = 2;
  o.distance_per_iteration_m = 6.0;
  o.flights_per_iteration = 1;
  o.validation_distance_m = 3.0;
  o.rollout.features = testing::small_features();
  o.rollout.safety_takeover = false;
  o.recording.frames = FrameEncoding::jpeg;
  o.out_dir = dir.path("run");
  o.runner = drone_runner(drone);
  o.camera = drone_camera(drone);
  DaggerSummary s;
  try {
    s = run_dagger(o);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  stop = true;
  serve.join();
  ASSERT_EQ(s.iterations.size(), 2u);
  EXPECT_EQ(s.iterations[0].pilot, "expert");
  EXPECT_EQ(s.iterations[1].pilot, "policy-1");
  for (const auto& it : s.iterations) {
    EXPECT_GE(it.distance_m, 6.0);
    EXPECT_GT(it.frames, 40);
    EXPECT_EQ(it.labelled, it.frames);  // the emulator's expert labelled every frame
  }
  // the recordings hold the drone's frames and camera; the policies carry that camera
  RecordingReader reader(dir.path("run/iteration-2.db"));
  ASSERT_TRUE(reader.run().camera.has_value());
  EXPECT_TRUE(same_camera(*reader.run().camera, *o.camera));
  const auto policy = load_policy(s.best_model_path);
  ASSERT_TRUE(policy->info().camera.has_value());
  EXPECT_TRUE(same_camera(*policy->info().camera, *o.camera));
  // three takeoffs and landings: two iterations and the validation flight
  int takeoffs = 0, lands = 0;
  for (const auto& e : emulator.summary().events) {
    takeoffs += e.what == "takeoff";
    lands += e.what == "land";
  }
  EXPECT_EQ(takeoffs, 3);
  EXPECT_EQ(lands, 3);
}

}  // namespace
}  // namespace forestpilot
