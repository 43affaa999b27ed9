// Tests src/forestpilot/dagger/teachers.cpp: the teacher registry, and a teacher written here
// without touching dagger/ that DAgger and the rollouts take by name.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "forestpilot/core/error.hpp"
#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/dagger/teachers.hpp"
#include "forestpilot/learning/linear_model.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"
#include "query.hpp"
#include "test_worlds.hpp"

namespace forestpilot {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// A teacher of its own: it would always hold one command ("steady"), labels every step while
// flying with it, flies its demonstrations with it, and never takes over. It sees only what the
// vehicle offers (the ground truth, to count the flights it teaches).
class SteadyPilot : public Pilot {
 public:
  explicit SteadyPilot(double command) : command_(command) {}
  double decide(const PilotInput&) override { return command_; }
  std::string name() const override { return "steady"; }

 private:
  double command_;
};

class SteadyFlightTeacher : public FlightTeacher {
 public:
  explicit SteadyFlightTeacher(double command) : pilot_(command) {}
  Pilot* labeller() override { return &pilot_; }
  Pilot* demonstrator() override { return &pilot_; }
  SafetyMonitor* monitor(const Pilot&) override { return nullptr; }

 private:
  SteadyPilot pilot_;
};

class SteadyTeacher : public Teacher {
 public:
  explicit SteadyTeacher(double command) : command_(command) {}
  std::string name() const override { return "steady"; }
  std::string label_source() const override { return "steady"; }
  bool labels_online() const override { return true; }
  bool takes_over() const override { return false; }
  nlohmann::json fingerprint() const override {
    return {{"name", name()}, {"settings", {{"command", command_}}}};
  }
  std::unique_ptr<FlightTeacher> teach(const TeacherContext& context) const override {
    if (!context.vehicle.ground_truth()) return nullptr;  // this one teaches in simulators only
    return std::make_unique<SteadyFlightTeacher>(command_);
  }

 private:
  double command_;
};

void register_steady() {
  register_teacher("steady", [](const nlohmann::json& settings) {
    return std::make_shared<SteadyTeacher>(settings.is_null() ? 0.0
                                                              : settings.value("command", 0.0));
  });
}

TEST(Teachers, TheExpertIsRegisteredAndAnUnknownNameListsTheKnownOnes) {
  const auto expert = make_teacher("expert");
  EXPECT_EQ(expert->name(), "expert");
  EXPECT_EQ(expert->label_source(), "expert");
  EXPECT_TRUE(expert->labels_online());
  EXPECT_TRUE(expert->takes_over());
  EXPECT_EQ(expert->fingerprint().at("settings").at("horizon_s"), 2.5);  // named settings
  EXPECT_EQ(&*default_teacher(), &*default_teacher());
  EXPECT_EQ(default_teacher()->name(), "expert");
  try {
    make_teacher("nobody");
    FAIL() << "an unknown teacher was made";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'nobody'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expert"), std::string::npos) << e.what();
  }
  // the expert's settings are checked by name
  EXPECT_THROW(make_teacher("expert", {{"horizon_seconds", 2.0}}), Error);
  EXPECT_THROW(make_teacher("expert", {{"command_levels", 4}}), Error);  // even levels
  EXPECT_EQ(make_teacher("expert", {{"knowledge", "full_map"}})->needs_obstacle_ids(), false);
}

// The expert never teaches a vehicle it cannot plan on (a drone): it declines, rather than
// labelling from a simulator that is not there.
TEST(Teachers, TheExpertDeclinesAVehicleThatIsNotTheSimulator) {
  class Elsewhere : public Vehicle {
   public:
    bool next_observation(Observation&) override { return false; }
    void send_command(double) override {}
    double control_period_s() const override { return 0.1; }
    CameraSpec camera() const override { return {}; }
    double now_s() const override { return 0.0; }
  } drone;
  EXPECT_EQ(make_teacher("expert")->teach({drone, 1}), nullptr);
}

// A teacher added in this file only (no line of dagger/ names it): DAgger takes it by name, it
// flies iteration 1, labels the policy's flights under its own source, the policies learn its
// labels, and the policies are scored against it.
TEST(Teachers, ANewTeacherTeachesDaggerThroughTheRegistry) {
  register_steady();
  EXPECT_NE(std::find(teacher_names().begin(), teacher_names().end(), "steady"),
            teacher_names().end());
  TempDir dir("teacher_steady");
  const std::string world = dir.path("world.yaml");
  testing::write_text(world, testing::forest_yaml(0.02));
  DaggerOptions o;
  o.world = world;
  o.seed = 3;
  o.iterations = 2;
  o.distance_per_iteration_m = 20.0;
  o.flights_per_iteration = 2;
  o.validation_distance_m = 10.0;
  TrainerOptions ridge;
  ridge.lambda = 100.0;
  o.learner = std::make_shared<RidgeLearner>(ridge);
  o.rollout.features = testing::small_features();
  o.rollout.teacher = make_teacher("steady", {{"command", 0.25}});
  o.label_source = o.rollout.teacher->label_source();
  o.out_dir = dir.path("run");
  const DaggerSummary s = run_dagger(o);
  ASSERT_TRUE(s.pending.empty()) << s.pending;
  ASSERT_EQ(s.iterations.size(), 2u);
  EXPECT_EQ(s.iterations[0].pilot, "steady");  // the teacher flew the first iteration
  EXPECT_EQ(s.iterations[1].pilot, "policy-1");
  EXPECT_EQ(s.iterations[1].interventions, 0);  // it never takes over

  // its labels, under its source, on every frame of both iterations
  const std::string db2 = (fs::path(o.out_dir) / "iteration-2.db").string();
  EXPECT_EQ(testing::query_row(db2,
                               "SELECT COUNT(*) FROM labels WHERE source = 'steady' AND "
                               "value = 0.25")[0],
            testing::query_row(db2, "SELECT COUNT(*) FROM frames")[0]);
  EXPECT_EQ(testing::query_row(db2, "SELECT COUNT(*) FROM labels WHERE source = 'expert'")[0], 0);
  // the policy learnt the constant command
  const auto p1 = load_policy((fs::path(o.out_dir) / "policy-1.json").string());
  const auto* linear = dynamic_cast<const LinearPolicy*>(p1.get());
  ASSERT_NE(linear, nullptr);
  EXPECT_NEAR(linear->offset(), 0.25, 1e-6);
  // scored against the steady teacher: policy 1 flies its command, so it mimics it exactly
  ASSERT_EQ(s.policy_scores.size(), 2u);
  EXPECT_NEAR(s.policy_scores[0], 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(s.policy_scores[0], s.iterations[1].imitation_mse);
  // a resume with the teacher's other settings is another run
  DaggerOptions other = o;
  other.resume = true;
  other.rollout.teacher = make_teacher("steady", {{"command", -0.25}});
  EXPECT_THROW(run_dagger(other), Error);
}

}  // namespace
}  // namespace forestpilot
