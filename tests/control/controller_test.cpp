// Tests src/forestpilot/control/controller.cpp: the one control loop.
#include "forestpilot/control/controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "../vision/test_images.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

// A vehicle that replays shifted synthetic frames and remembers the commands it got.
class FakeVehicle : public Vehicle {
 public:
  explicit FakeVehicle(int steps, int respawn_at = -1) : steps_(steps), respawn_at_(respawn_at) {
    base_ = testing::forest_like_frame(160, 120, 1);
  }
  bool next_observation(Observation& obs) override {
    if (step_ >= steps_) return false;
    obs.time_s = step_ * 0.1;
    obs.frame_index = step_;
    obs.frame = testing::shifted(base_, step_ % 3, 0);
    obs.imu.lateral_velocity_mps = 0.1 * step_;
    obs.imu.yaw_rad = 0.01 * step_;
    obs.segment = (respawn_at_ >= 0 && step_ >= respawn_at_) ? 1 : 0;
    ++step_;
    return true;
  }
  void send_command(double u) override { commands.push_back(u); }
  double control_period_s() const override { return 0.1; }
  std::vector<double> commands;

 private:
  int steps_, respawn_at_, step_ = 0;
  cv::Mat base_;
};

class ConstantPilot : public Pilot {
 public:
  explicit ConstantPilot(double u) : u_(u) {}
  double decide(const PilotInput& input) override {
    last_history = input.features[input.features.size() - 9];
    return u_;
  }
  void reset() override { ++resets; }
  std::string name() const override { return "constant"; }
  int resets = 0;
  float last_history = 0;

 private:
  double u_;
};

class Recorder : public FlightObserver {
 public:
  void on_step(const FlightStep& s) override {
    steps.push_back(s.step);
    commands.push_back(s.command);
    labels.push_back(s.label.value_or(NAN));
    interventions.push_back(s.intervention);
    flow_mean.push_back(s.features[(2 * 15 + 7) * 58 + 55]);
    history.push_back(s.features[s.features.size() - 9]);
  }
  std::vector<std::int64_t> steps;
  std::vector<double> commands, labels;
  std::vector<bool> interventions;
  std::vector<float> flow_mean, history;
};

class AlwaysTakeOver : public SafetyMonitor {
 public:
  bool should_take_over(const PilotInput& input, double) override {
    return input.observation.frame_index == 4;
  }
  double takeover_command(const PilotInput&) override { return -0.9; }
};

FeatureExtractor small_extractor() {
  return FeatureExtractor(FeatureOptions{});
}

TEST(Fly, RunsThePilotAndWritesTheFlightFeatures) {
  FakeVehicle vehicle(10);
  auto extractor = small_extractor();
  ConstantPilot pilot(0.5);
  Recorder rec;
  const auto summary = fly(vehicle, extractor, pilot, nullptr, nullptr, &rec, {});
  EXPECT_EQ(summary.steps, 10);
  EXPECT_TRUE(summary.vehicle_ended);
  ASSERT_EQ(vehicle.commands.size(), 10u);
  for (double u : vehicle.commands) EXPECT_EQ(u, 0.5);
  // command history (tau = 0.1 s) of a held 0.5 command: 0 before the first, then rising
  EXPECT_EQ(rec.history[0], 0.0f);
  EXPECT_NEAR(rec.history[1], 0.5 * (1 - std::exp(-1.0)), 1e-6);
  // flow is zero on the first frame and sees the shift afterwards
  EXPECT_EQ(rec.flow_mean[0], 0.0f);
  EXPECT_GT(rec.flow_mean[1], 0.3f);
}

TEST(Fly, LabelsAreRecordedAndBetaExecutesThem) {
  ConstantPilot pilot(0.2), expert(-0.7);
  {
    FakeVehicle vehicle(6);
    auto extractor = small_extractor();
    Recorder rec;
    fly(vehicle, extractor, pilot, &expert, nullptr, &rec, {});
    for (std::size_t i = 0; i < rec.labels.size(); ++i) {
      EXPECT_EQ(rec.labels[i], -0.7);
      EXPECT_EQ(vehicle.commands[i], 0.2);
    }
  }
  {
    FakeVehicle vehicle(6);
    auto extractor = small_extractor();
    FlightOptions o;
    o.beta = 1.0;
    fly(vehicle, extractor, pilot, &expert, nullptr, nullptr, o);
    for (double u : vehicle.commands) EXPECT_EQ(u, -0.7);
  }
}

TEST(Fly, SafetyMonitorInterventionsAreExecutedAndCounted) {
  FakeVehicle vehicle(8);
  auto extractor = small_extractor();
  ConstantPilot pilot(0.3);
  AlwaysTakeOver monitor;
  Recorder rec;
  const auto summary = fly(vehicle, extractor, pilot, nullptr, &monitor, &rec, {});
  EXPECT_EQ(summary.interventions, 1);
  EXPECT_EQ(vehicle.commands[4], -0.9);
  EXPECT_TRUE(rec.interventions[4]);
  EXPECT_FALSE(rec.interventions[3]);
}

TEST(Fly, ANewSegmentResetsFlowHistoryAndPilots) {
  FakeVehicle vehicle(8, /*respawn_at=*/5);
  auto extractor = small_extractor();
  ConstantPilot pilot(0.4);
  Recorder rec;
  const auto summary = fly(vehicle, extractor, pilot, nullptr, nullptr, &rec, {});
  EXPECT_EQ(summary.segments, 2);
  EXPECT_EQ(pilot.resets, 2);
  EXPECT_GT(rec.history[4], 0.0f);
  EXPECT_EQ(rec.history[5], 0.0f);
  EXPECT_EQ(rec.flow_mean[5], 0.0f);
  EXPECT_GT(rec.flow_mean[6], 0.3f);
}

TEST(Fly, TimeLimitAndInvalidOptions) {
  FakeVehicle vehicle(100);
  auto extractor = small_extractor();
  ConstantPilot pilot(0.0);
  FlightOptions o;
  o.max_time_s = 0.45;
  EXPECT_EQ(fly(vehicle, extractor, pilot, nullptr, nullptr, nullptr, o).steps, 5);
  o.beta = 2.0;
  EXPECT_THROW(fly(vehicle, extractor, pilot, nullptr, nullptr, nullptr, o), Error);
}

}  // namespace
}  // namespace forestpilot
