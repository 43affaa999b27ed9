// Tests src/forestpilot/studio/teaching.cpp and the person in the loop: flights paced to real
// time, a person's demonstration and takeover from the page, and DAgger waiting for a person's
// relabelling (the page's calls made by a scripted person over HTTP).
#include "forestpilot/studio/teaching.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "../dagger/test_worlds.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/data/recording.hpp"
#include "studio_fixtures.hpp"

// after Eigen (through test_worlds.hpp): httplib.h brings resolv.h, whose _res macro breaks
// Eigen's headers
#include <httplib.h>

namespace forestpilot::studio {
namespace {

using nlohmann::json;
using testing::ScriptedPage;
using testing::TempDir;
using Clock = std::chrono::steady_clock;

struct Frame {
  double label = 0.0;  // NaN: none
  double command = 0.0;
  bool intervention = false;
};

std::vector<Frame> frames_of(const std::string& db, const std::string& source) {
  SampleFilter f;
  f.label_source = source;
  f.require_label = false;
  std::vector<Frame> out;
  RecordingReader(db).for_each_sample(f, [&](const Sample& s) {
    out.push_back({s.label, s.command, s.intervention});
  });
  return out;
}

struct World {
  TempDir dir{"studio_teaching"};
  sim::World world;
  World() : world(load(dir)) {}
  static sim::World load(const TempDir& d) {
    testing::write_text(d.path("world.yaml"), testing::forest_yaml(0.02));
    return sim::World::load(d.path("world.yaml"), 4);
  }
};

RolloutOptions small_options() {
  RolloutOptions o;
  o.features = testing::small_features();
  return o;
}

TEST(PacedVehicle, FliesTheSimulatorInRealTime) {
  World w;
  RolloutSpec spec;
  spec.distance_m = 2.0;  // 2 s at 1 m/s
  spec.pilot = testing::constant_pilot(small_options().features.layout(), 0.0);
  RolloutOptions o = small_options();
  o.label = false;
  o.safety_takeover = false;
  const auto fast_start = Clock::now();
  const FlightResult fast =
      run_rollout(w.world, std::make_shared<const sim::Renderer>(w.world), spec, o);
  const double fast_s = std::chrono::duration<double>(Clock::now() - fast_start).count();
  o.pace = 1.0;
  const auto paced_start = Clock::now();
  const FlightResult paced =
      run_rollout(w.world, std::make_shared<const sim::Renderer>(w.world), spec, o);
  const double paced_s = std::chrono::duration<double>(Clock::now() - paced_start).count();
  EXPECT_EQ(paced.steps, fast.steps);  // the same flight, only slower
  EXPECT_GE(paced_s, 0.9 * paced.flight_time_s);
  EXPECT_LT(fast_s, paced_s);
}

TEST(PersonRunner, ADemonstrationIsLabelledWithThePersonsCommands) {
  World w;
  drivers::PersonAtKeys person;
  LiveView live(&person);
  ScriptedPage page(
      live, [](double) { return false; }, [](double) { return 0.3; });
  RolloutSpec spec;  // no pilot: the person flies
  spec.distance_m = 2.0;
  spec.iteration = 1;
  const std::string db = w.dir.path("demo.db");
  Recorder rec(db, small_options().features.layout(), {});
  std::mutex mutex;
  const FlightRunner runner = person_runner(person, live, "alice");
  const auto results = runner(w.world, {spec}, small_options(), 2, {&rec, &mutex}, {});
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].spec.pilot_name, "human");
  const auto frames = frames_of(db, "human");
  ASSERT_GT(frames.size(), 10u);
  for (const Frame& f : frames) {
    EXPECT_DOUBLE_EQ(f.label, 0.3);
    EXPECT_DOUBLE_EQ(f.command, 0.3);  // the person flew
  }
  EXPECT_EQ(RecordingReader(db).label_coverage("expert").labelled, 0);
  EXPECT_EQ(RecordingReader(db).segments()[0].pilot, "human");
}

TEST(PersonRunner, ThePersonsTakeoverFramesAreInterventionsLabelledWithTheirCommand) {
  World w;
  drivers::PersonAtKeys person;
  LiveView live(&person);
  // the person holds the takeover from 0.8 s to 1.8 s, steering right
  ScriptedPage page(
      live, [](double t) { return t > 0.8 && t < 1.8; }, [](double) { return -0.6; });
  RolloutSpec spec;
  spec.distance_m = 3.0;
  spec.iteration = 2;
  spec.pilot = testing::constant_pilot(small_options().features.layout(), 0.1, "policy-1");
  spec.pilot_name = "policy-1";
  const std::string db = w.dir.path("takeover.db");
  Recorder rec(db, small_options().features.layout(), {});
  std::mutex mutex;
  const auto results =
      person_runner(person, live, "alice")(w.world, {spec}, small_options(), 1, {&rec, &mutex}, {});
  ASSERT_EQ(results.size(), 1u);
  const auto frames = frames_of(db, "human");
  int taken = 0;
  for (const Frame& f : frames) {
    if (f.intervention) {
      ++taken;
      EXPECT_DOUBLE_EQ(f.label, -0.6);
      EXPECT_DOUBLE_EQ(f.command, -0.6);
    } else {
      EXPECT_TRUE(std::isnan(f.label)) << "a frame the person did not take over has a label";
      EXPECT_DOUBLE_EQ(f.command, 0.1);
    }
  }
  // about 1 s of 3 at 10 Hz (the page's timing is loose on a loaded machine)
  EXPECT_GE(taken, 5);
  EXPECT_LE(taken, 16);
  EXPECT_EQ(results[0].interventions, taken);
}

TEST(PersonRunner, TheEmergencyButtonEndsTheFlightAndTheStage) {
  World w;
  drivers::PersonAtKeys person;
  LiveView live(&person);
  std::atomic<bool> pressed{false};
  std::thread page([&] {
    const auto start = Clock::now();
    while (Clock::now() - start < std::chrono::seconds(3)) {
      const bool now = Clock::now() - start > std::chrono::milliseconds(700);
      live.input(0.0, false, now, false);
      if (now) pressed = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  RolloutSpec spec;
  spec.distance_m = 30.0;  // 30 s unless stopped
  spec.pilot = testing::constant_pilot(small_options().features.layout(), 0.0);
  const auto start = Clock::now();
  try {
    person_runner(person, live, "alice")(w.world, {spec}, small_options(), 1, {}, {});
    ADD_FAILURE() << "the stage went on after the emergency button";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("emergency"), std::string::npos) << e.what();
  }
  EXPECT_LT(Clock::now() - start, std::chrono::seconds(5));
  page.join();
  EXPECT_TRUE(pressed);
}

// Two iterations of 3 m, one flight each, in the test world: a person's run in seconds.
DaggerOptions taught_run(const World& w) {
  DaggerOptions o;
  o.world = w.dir.path("world.yaml");
  o.seed = 4;
  o.iterations = 2;
  o.distance_per_iteration_m = 3.0;
  o.flights_per_iteration = 1;
  o.validation_distance_m = 1.5;
  TrainerOptions t;
  t.lambda = 10.0;
  o.learner = std::make_shared<RidgeLearner>(t);
  o.rollout.features = testing::small_features();
  o.rollout.safety_takeover = false;
  o.label_source = "human";
  o.out_dir = w.dir.path("run");
  return o;
}

StudioOptions any_port_as(const std::string& labeller) {
  StudioOptions so;
  so.port = 0;
  so.labeller = labeller;
  return so;
}

TEST(TeachDagger, WaitsForThePersonsRelabellingThenTrainsAndGoesOn) {
  World w;
  DaggerOptions o = taught_run(w);

  StudioServer server(any_port_as("alice"));
  drivers::PersonAtKeys person;
  LiveView live(&person);
  server.set_live(&live);
  server.start();

  // the person: flies iteration 1 steering gently left, then relabels what the page offers
  std::atomic<bool> stop{false};
  std::atomic<int> relabelled{0};
  ScriptedPage page(
      live, [](double) { return false; }, [](double time) { return 0.2 * std::sin(time); });
  std::thread labeller([&] {
    httplib::Client client("127.0.0.1", server.port());
    while (!stop) {
      const auto session = client.Get("/api/session");
      if (session && session->status == 200) {
        const json listed = json::parse(session->body);
        for (const auto& r : listed["recordings"]) {
          const std::string base = "/api/recordings/" + std::to_string(r["id"].get<int>());
          const json frames = json::parse(client.Get(base + "/frames")->body)["frames"];
          json labels = json::array();
          for (std::size_t i = 0; i < frames.size(); ++i)
            if (frames[i]["label"].is_null()) labels.push_back({i, -0.1});
          if (!labels.empty()) {
            const auto posted =
                client.Post(base + "/labels", json{{"labels", labels}}.dump(), "application/json");
            if (posted && posted->status == 200) ++relabelled;
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::vector<std::string> lines;
  TeachOptions teach;
  teach.poll_s = 0.1;
  const DaggerSummary s = teach_dagger(o, server, live, person, "alice", teach,
                                       [&](std::string_view l) { lines.emplace_back(l); });
  stop = true;
  labeller.join();

  EXPECT_TRUE(s.pending.empty()) << s.pending;
  ASSERT_EQ(s.iterations.size(), 2u);
  EXPECT_GE(relabelled.load(), 1);
  EXPECT_TRUE(std::filesystem::exists(o.out_dir + "/policy-2.json"));
  // scored against the person's labels, not the simulated expert's: policy 1 on iteration 2's
  // relabelled frames; policy 2 not yet, its validation flights are not relabelled
  ASSERT_EQ(s.policy_scores.size(), 2u);
  EXPECT_TRUE(std::isfinite(s.policy_scores[0]));
  EXPECT_TRUE(std::isnan(s.policy_scores[1]));
  EXPECT_EQ(s.best_policy, 1);
  // iteration 1: the person's demonstration, fully labelled by flying
  const auto demo = frames_of(iteration_recording(o.out_dir, 1), "human");
  ASSERT_FALSE(demo.empty());
  for (const Frame& f : demo) EXPECT_FALSE(std::isnan(f.label));
  EXPECT_EQ(RecordingReader(iteration_recording(o.out_dir, 1)).segments()[0].pilot, "human");
  // iteration 2: the policy flew, the person relabelled every frame
  const auto it2 = frames_of(iteration_recording(o.out_dir, 2), "human");
  ASSERT_FALSE(it2.empty());
  for (const Frame& f : it2) EXPECT_DOUBLE_EQ(f.label, -0.1);
  bool asked = false;
  for (const auto& l : lines)
    if (l.find("relabel the policy's flight at http://127.0.0.1:") != std::string::npos)
      asked = true;
  EXPECT_TRUE(asked) << "the run never printed the page's address";
}

TEST(TeachDagger, StoppedWhileWaitingResumesWhereTheLabelsStand) {
  World w;
  DaggerOptions o = taught_run(w);
  StudioServer server(any_port_as("alice"));
  drivers::PersonAtKeys person;
  LiveView live(&person);
  server.set_live(&live);
  server.start();
  ScriptedPage page(
      live, [](double) { return false; }, [](double) { return 0.1; });

  // day 1: the person labels the first 10 frames of iteration 2, then the run is stopped
  std::atomic<bool> stop{false};
  std::thread first_day([&] {
    while (server.frames(0) == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    httplib::Client client("127.0.0.1", server.port());
    json labels = json::array();
    for (int i = 0; i < 10; ++i) labels.push_back({i, 0.4});
    client.Post("/api/recordings/0/labels", json{{"labels", labels}}.dump(), "application/json");
    stop = true;
  });
  TeachOptions teach;
  teach.poll_s = 0.05;
  teach.stop = &stop;
  const DaggerSummary stopped = teach_dagger(o, server, live, person, "alice", teach);
  first_day.join();
  EXPECT_FALSE(stopped.pending.empty()) << "a stopped run says what it waits for";
  const std::string it2 = iteration_recording(o.out_dir, 2);
  const auto segments = RecordingReader(it2).segments();

  // day 2: --resume; nothing is flown again, the labels given stay, the rest are added
  o.resume = true;
  std::atomic<bool> never{false};
  teach.stop = &never;
  std::thread second_day([&] {
    int id = -1;
    httplib::Client client("127.0.0.1", server.port());
    while (id < 0) {
      const auto session = client.Get("/api/session");
      const json listed = json::parse(session->body);
      if (!listed["recordings"].empty()) id = listed["recordings"][0]["id"];
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const std::string base = "/api/recordings/" + std::to_string(id);
    const json frames = json::parse(client.Get(base + "/frames")->body)["frames"];
    EXPECT_DOUBLE_EQ(frames[3]["label"].get<double>(), 0.4);  // day 1's label, kept
    json labels = json::array();
    for (std::size_t i = 10; i < frames.size(); ++i) labels.push_back({i, -0.2});
    client.Post(base + "/labels", json{{"labels", labels}}.dump(), "application/json");
  });
  const DaggerSummary done = teach_dagger(o, server, live, person, "alice", teach);
  second_day.join();
  EXPECT_TRUE(done.pending.empty()) << done.pending;
  EXPECT_TRUE(std::filesystem::exists(o.out_dir + "/policy-2.json"));
  const auto again = RecordingReader(it2).segments();
  ASSERT_EQ(again.size(), segments.size()) << "iteration 2 was flown again";
  EXPECT_EQ(again[0].frames, segments[0].frames);
  const auto labels = frames_of(it2, "human");
  EXPECT_DOUBLE_EQ(labels[3].label, 0.4);
  EXPECT_DOUBLE_EQ(labels.back().label, -0.2);
}

}  // namespace
}  // namespace forestpilot::studio
