// Tests src/forestpilot/experts/expert_teacher.cpp: the simulated expert as a Teacher, and its
// settings as named JSON.
#include "forestpilot/experts/expert_teacher.hpp"

#include <gtest/gtest.h>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

sim::Obstacle tree(double x, double y, double r) {
  sim::Obstacle o;
  o.kind = sim::ObstacleKind::tree;
  o.x_m = x;
  o.y_m = y;
  o.radius_m = r;
  o.z_min_m = 0.0;
  o.z_max_m = 8.0;
  return o;
}

// The dense preset's vehicle and camera with one tree ahead.
sim::World one_tree() {
  sim::WorldParams p = sim::World::from_preset("dense", 1).params();
  p.populations.clear();
  return sim::World(p, {tree(4.0, 0.0, 0.3)}, {}, 1);
}

TEST(ExpertTeacher, SettingsAreNamedJsonAndRoundTrip) {
  ExpertOptions o;
  o.knowledge = ExpertKnowledge::full_map;
  o.w_room = 2.5;
  o.takeover_margin_m = 0.1;
  o.noise_stddev = 0.05;
  o.seed = 99;
  const nlohmann::json j = o;
  EXPECT_EQ(j.at("knowledge"), "full_map");
  EXPECT_EQ(j.at("w_room"), 2.5);
  EXPECT_EQ(j.at("takeover_margin_m"), 0.1);
  EXPECT_EQ(nlohmann::json(j.get<ExpertOptions>()), j);
  // a field left out keeps its default; an unknown one or a wrong type is an error naming it
  const auto partial = nlohmann::json{{"memory_s", 3.0}}.get<ExpertOptions>();
  EXPECT_EQ(partial.memory_s, 3.0);
  EXPECT_EQ(partial.horizon_s, ExpertOptions{}.horizon_s);
  try {
    (void)nlohmann::json{{"memory", 3.0}}.get<ExpertOptions>();
    FAIL() << "an unknown field was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'memory'"), std::string::npos) << e.what();
  }
  try {
    (void)nlohmann::json{{"memory_s", "long"}}.get<ExpertOptions>();
    FAIL() << "a string was accepted as a number";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'memory_s'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(expert_teacher_from_settings({{"knowledge", "psychic"}}), Error);
}

// On the simulator: the labels are an ExpertPilot's with the flight's seed, the takeover command
// is the step's label, and the expert never watches its own demonstration.
TEST(ExpertTeacher, LabelsAsTheExpertOfTheFlightAndWatchesOnlyOtherPilots) {
  const sim::World world = one_tree();
  sim::SimOptions so;
  so.render = false;
  ExpertOptions noisy;
  noisy.noise_stddev = 0.2;  // the seed shows in every label
  const auto teacher = expert_teacher(noisy);
  EXPECT_TRUE(teacher->needs_obstacle_ids());  // what the camera shows: visible knowledge
  EXPECT_EQ(teacher->fingerprint().at("settings").count("seed"), 0u);

  sim::SimVehicle a(world, so), b(world, so);
  const auto taught = teacher->teach({a, 7});
  ASSERT_NE(taught, nullptr);
  ExpertPilot reference(b, expert_flight_options(noisy, 7));
  Pilot* labeller = taught->labeller();
  ASSERT_NE(labeller, nullptr);
  Pilot* demonstrator = taught->demonstrator();
  ASSERT_NE(demonstrator, nullptr);
  EXPECT_EQ(taught->monitor(*demonstrator), nullptr);
  class Other : public Pilot {
   public:
    double decide(const PilotInput&) override { return 0.0; }
    std::string name() const override { return "other"; }
  } other;
  SafetyMonitor* monitor = taught->monitor(other);
  ASSERT_NE(monitor, nullptr);

  Observation oa, ob;
  ASSERT_TRUE(a.next_observation(oa));
  ASSERT_TRUE(b.next_observation(ob));
  labeller->reset();
  reference.reset();
  bool took_over = false;
  for (int step = 0; step < 40; ++step) {
    const double label = labeller->decide({oa, {}, 0.0});
    EXPECT_EQ(label, reference.decide({ob, {}, 0.0})) << "step " << step;
    // straight at the tree: the monitor takes over with the step's label
    if (monitor->should_take_over({oa, {}, 0.0}, 0.0)) {
      took_over = true;
      EXPECT_EQ(monitor->takeover_command({oa, {}, 0.0}), label);
    }
    a.send_command(0.0);
    b.send_command(0.0);
    ASSERT_TRUE(a.next_observation(oa));
    ASSERT_TRUE(b.next_observation(ob));
  }
  EXPECT_TRUE(took_over) << "flying straight at a tree 4 m ahead";
}

}  // namespace
}  // namespace forestpilot
