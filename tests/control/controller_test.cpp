// Tests src/forestpilot/control/controller.cpp: the one control loop.
#include "forestpilot/control/controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "../vision/test_images.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

// A vehicle that replays shifted synthetic frames and remembers the commands it got. Its clock
// runs at 0.1 s per step, plus jitter (frame times on a real link) and whatever a test adds while
// a step is being computed (a stall).
class FakeVehicle : public Vehicle {
 public:
  explicit FakeVehicle(int steps, int respawn_at = -1) : steps_(steps), respawn_at_(respawn_at) {
    base_ = testing::forest_like_frame(160, 120, 1);
  }
  bool next_observation(Observation& obs) override {
    if (step_ >= steps_) return false;
    if (step_ == bad_frame_at) {
      obs.frame = cv::Mat(7, 9, CV_8UC1, cv::Scalar(0));  // not a camera frame of this run
      ++step_;
      return true;
    }
    const double jitter = jitter_s.empty() ? 0.0 : jitter_s[step_ % jitter_s.size()];
    clock_s = step_ * 0.1 + jitter;
    obs.time_s = clock_s;
    obs.frame_index = step_;
    obs.frame = testing::shifted(base_, step_ % 3, 0);
    obs.imu.lateral_velocity_mps = 0.1 * step_;
    obs.imu.yaw_rad = 0.01 * step_;
    obs.segment = (respawn_at_ >= 0 && step_ >= respawn_at_) ? 1 : 0;
    ++step_;
    return true;
  }
  void send_command(double u) override {
    commands.push_back(u);
    if (throw_on_command >= 0 && static_cast<int>(commands.size()) > throw_on_command)
      throw Error("fake vehicle: link lost");
  }
  double control_period_s() const override { return 0.1; }
  CameraSpec camera() const override { return {160, 120, 10.0, 93.0}; }
  double now_s() const override { return clock_s; }
  std::vector<double> commands;
  double clock_s = 0.0;
  std::vector<double> jitter_s;  // added to the nominal time of step k: jitter_s[k % size]
  int bad_frame_at = -1;         // a frame the extractor refuses
  int throw_on_command = -1;     // send_command throws after this many commands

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
  ASSERT_EQ(vehicle.commands.size(), 11u);  // 10 steps, then the hover of the end
  for (int k = 0; k < 10; ++k) EXPECT_EQ(vehicle.commands[k], 0.5);
  EXPECT_EQ(vehicle.commands.back(), 0.0);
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
    for (int k = 0; k < 6; ++k) EXPECT_EQ(vehicle.commands[k], -0.7);
  }
}

// Counts its decisions: a pilot that labels its own flight is asked once per step.
class CountingPilot : public ConstantPilot {
 public:
  using ConstantPilot::ConstantPilot;
  double decide(const PilotInput& input) override {
    ++decisions;
    return ConstantPilot::decide(input);
  }
  int decisions = 0;
};

class StepLog : public FlightObserver {
 public:
  void on_step(const FlightStep& s) override { steps.push_back(s); }
  struct Copy {
    std::optional<double> label;
    bool self_labelled, stalled;
    double command;
    Copy(const FlightStep& s)
        : label(s.label), self_labelled(s.self_labelled), stalled(s.stalled), command(s.command) {}
  };
  std::vector<Copy> steps;
};

TEST(Fly, APilotLabellingItsOwnFlightIsAskedOncePerStep) {
  FakeVehicle vehicle(5);
  auto extractor = small_extractor();
  CountingPilot pilot(0.35);
  StepLog log;
  fly(vehicle, extractor, pilot, &pilot, nullptr, &log, {});
  EXPECT_EQ(pilot.decisions, 5);
  ASSERT_EQ(log.steps.size(), 5u);
  for (const auto& s : log.steps) {
    EXPECT_TRUE(s.self_labelled);
    EXPECT_EQ(s.label, 0.35);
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

TEST(SpineFeatures, MemoryAndLookaheadAreWrittenAndForgottenAtANewSegment) {
  FeatureOptions o;
  o.memory_s = {1.0};
  o.lookahead_s = 0.1;
  FeatureExtractor extractor(o);
  SpineFeatures spine(extractor);
  const FeatureLayout& layout = spine.layout();
  const int memory = layout.offset(layout.find_group("memory_1s"));
  const int ahead_drift = layout.offset(layout.find_group("ahead_drift_0.1s"));
  const int drift = layout.offset(layout.find_group(kDrift));
  // the current frame's profile of value k in window column c (the mean over the rows)
  const auto profile = [&](std::span<const float> f, int c, int k) {
    double sum = 0.0;
    for (int r = 0; r < layout.grid_y(); ++r)
      sum += f[static_cast<std::size_t>((r * layout.grid_x() + c) * layout.window_stride() + k)];
    return sum / layout.grid_y();
  };
  FakeVehicle vehicle(8, /*respawn_at=*/5);
  Observation obs;
  for (int step = 0; vehicle.next_observation(obs); ++step) {
    const bool new_segment = spine.compute(obs, 0.3);
    const auto f = spine.features();
    EXPECT_EQ(new_segment, step == 0 || step == 5);
    double largest_gap = 0.0;  // between the memory and the current frame
    for (int c = 0; c < layout.grid_x(); ++c)
      for (int k = 0; k < layout.window_stride(); ++k)
        largest_gap = std::max(
            largest_gap, std::abs(f[memory + c * layout.window_stride() + k] - profile(f, c, k)));
    if (new_segment) {
      EXPECT_LT(largest_gap, 1e-4) << "step " << step;  // the memory starts at this frame
      EXPECT_FLOAT_EQ(f[ahead_drift], f[drift]);        // no rate yet
    } else {
      EXPECT_GT(largest_gap, 1e-3) << "step " << step;  // it remembers earlier frames
      EXPECT_GT(f[ahead_drift], f[drift]);              // the drift grows: extrapolated up
    }
  }
}

// The command history advances by the measured time between frames, not the nominal period.
TEST(Fly, CommandHistoryUsesTheMeasuredFrameTimes) {
  FakeVehicle vehicle(12);
  vehicle.jitter_s = {0.0, 0.03, -0.02, 0.045, 0.0, -0.04};
  auto extractor = small_extractor();
  ConstantPilot pilot(0.8);
  Recorder rec;
  fly(vehicle, extractor, pilot, nullptr, nullptr, &rec, {});
  // tau = 0.1 s, the first history feature, recomputed from the frame times the vehicle gave
  double ema = 0.0, previous = 0.0;
  for (int k = 0; k < 12; ++k) {
    const double t = k * 0.1 + vehicle.jitter_s[k % vehicle.jitter_s.size()];
    if (k > 0) ema += (1 - std::exp(-(t - previous) / 0.1)) * (0.8 - ema);
    previous = t;
    EXPECT_NEAR(rec.history[k], ema, 1e-6) << "step " << k;
  }
  // with the nominal period the values would differ by far more than that
  EXPECT_GT(std::abs(rec.history[2] - 0.8 * (1 - std::exp(-2.0))), 1e-3);
}

// A pilot that takes `delay_s` of the vehicle's clock at step `at` (a stalled step on a real
// link), or throws there.
class SlowOrBrokenPilot : public ConstantPilot {
 public:
  SlowOrBrokenPilot(double u, FakeVehicle& v, int at, double delay_s, bool throws)
      : ConstantPilot(u), v_(v), at_(at), delay_s_(delay_s), throws_(throws) {}
  double decide(const PilotInput& input) override {
    if (input.observation.frame_index == at_) {
      if (throws_) throw Error("pilot failed");
      v_.clock_s += delay_s_;
    }
    return ConstantPilot::decide(input);
  }

 private:
  FakeVehicle& v_;
  int at_;
  double delay_s_;
  bool throws_;
};

TEST(Fly, AStalledStepHoversInsteadOfSendingAStaleCommand) {
  FakeVehicle vehicle(8);
  auto extractor = small_extractor();
  SlowOrBrokenPilot pilot(0.6, vehicle, 3, 0.3, false);
  StepLog log;
  const auto summary = fly(vehicle, extractor, pilot, nullptr, nullptr, &log, {});
  EXPECT_EQ(summary.stalled_steps, 1);
  EXPECT_EQ(vehicle.commands[2], 0.6);
  EXPECT_EQ(vehicle.commands[3], 0.0);  // 0.3 s late: hover
  EXPECT_TRUE(log.steps[3].stalled);
  EXPECT_EQ(vehicle.commands[4], 0.6);
  // a step just within the timeout is not stalled
  FakeVehicle quick(8);
  SlowOrBrokenPilot pilot2(0.6, quick, 3, 0.2, false);
  EXPECT_EQ(fly(quick, extractor, pilot2, nullptr, nullptr, nullptr, {}).stalled_steps, 0);
}

// Whatever throws in the loop, the vehicle's last command is a hover, and the error goes on.
TEST(Fly, FailsSafeWhenAPilotThrows) {
  FakeVehicle vehicle(8);
  auto extractor = small_extractor();
  SlowOrBrokenPilot pilot(0.6, vehicle, 4, 0.0, true);
  EXPECT_THROW(fly(vehicle, extractor, pilot, nullptr, nullptr, nullptr, {}), Error);
  ASSERT_EQ(vehicle.commands.size(), 5u);
  EXPECT_EQ(vehicle.commands[3], 0.6);
  EXPECT_EQ(vehicle.commands.back(), 0.0);
}

TEST(Fly, FailsSafeWhenTheLabellerThrows) {
  FakeVehicle vehicle(8);
  auto extractor = small_extractor();
  ConstantPilot pilot(-0.4);
  SlowOrBrokenPilot labeller(0.1, vehicle, 2, 0.0, true);
  EXPECT_THROW(fly(vehicle, extractor, pilot, &labeller, nullptr, nullptr, {}), Error);
  EXPECT_EQ(vehicle.commands.front(), -0.4);
  EXPECT_EQ(vehicle.commands.back(), 0.0);
}

TEST(Fly, FailsSafeWhenTheExtractorThrows) {
  FakeVehicle vehicle(8);
  vehicle.bad_frame_at = 3;
  auto extractor = small_extractor();
  ConstantPilot pilot(0.7);
  EXPECT_THROW(fly(vehicle, extractor, pilot, nullptr, nullptr, nullptr, {}), Error);
  ASSERT_EQ(vehicle.commands.size(), 4u);
  EXPECT_EQ(vehicle.commands[2], 0.7);
  EXPECT_EQ(vehicle.commands.back(), 0.0);
}

class FailingRecorder : public FlightObserver {
 public:
  void on_step(const FlightStep& s) override {
    if (s.step == 2) throw Error("recording.db: disk full");
  }
};

TEST(Fly, FailsSafeWhenTheRecorderThrows) {
  FakeVehicle vehicle(8);
  auto extractor = small_extractor();
  ConstantPilot pilot(0.7);
  FailingRecorder rec;
  EXPECT_THROW(fly(vehicle, extractor, pilot, nullptr, nullptr, &rec, {}), Error);
  ASSERT_EQ(vehicle.commands.size(), 4u);
  EXPECT_EQ(vehicle.commands.back(), 0.0);
}

class StopAfter : public FlightObserver {
 public:
  explicit StopAfter(int n) : n_(n) {}
  void on_step(const FlightStep&) override { ++seen_; }
  bool done() override { return seen_ >= n_; }

 private:
  int n_, seen_ = 0;
};

TEST(Fly, EveryNormalEndHovers) {
  auto extractor = small_extractor();
  ConstantPilot pilot(-0.9);
  {
    FakeVehicle vehicle(20);  // the observer ends it
    StopAfter stop(3);
    fly(vehicle, extractor, pilot, nullptr, nullptr, &stop, {});
    ASSERT_EQ(vehicle.commands.size(), 4u);
    EXPECT_EQ(vehicle.commands.back(), 0.0);
  }
  {
    FakeVehicle vehicle(20);  // the time limit ends it
    FlightOptions o;
    o.max_time_s = 0.25;
    fly(vehicle, extractor, pilot, nullptr, nullptr, nullptr, o);
    ASSERT_EQ(vehicle.commands.size(), 4u);
    EXPECT_EQ(vehicle.commands[2], -0.9);
    EXPECT_EQ(vehicle.commands.back(), 0.0);
  }
}

TEST(Fly, AVehicleThatFailsToHoverStillReportsTheFirstError) {
  FakeVehicle vehicle(8);
  vehicle.throw_on_command = 2;  // the third command (the hover after the pilot's error) throws
  auto extractor = small_extractor();
  SlowOrBrokenPilot pilot(0.6, vehicle, 2, 0.0, true);
  try {
    fly(vehicle, extractor, pilot, nullptr, nullptr, nullptr, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "pilot failed");
  }
  EXPECT_EQ(vehicle.commands.back(), 0.0);  // it was asked to hover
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

// A pilot that reads neither the visual features nor anything but the flight groups.
class BlindPilot : public ConstantPilot {
 public:
  BlindPilot() : ConstantPilot(0.5) {}
  bool uses_visual_features() const override { return false; }
};

class BlindRecorder : public Recorder {
 public:
  bool uses_visual_features() const override { return false; }
};

// The loop computes the paper's features only for whoever reads them; the flight groups always.
TEST(Fly, ComputesTheVisualFeaturesOnlyWhenAPilotOrTheObserverReadsThem) {
  auto flown = [](Pilot& pilot, Recorder& rec) {
    FakeVehicle vehicle(6);
    auto extractor = small_extractor();
    fly(vehicle, extractor, pilot, nullptr, nullptr, &rec, {});
    return rec;
  };
  BlindPilot blind;
  BlindRecorder blind_rec;
  const Recorder none = flown(blind, blind_rec);
  // no visual feature computed: the flow stays zero, the command history is current
  EXPECT_EQ(*std::max_element(none.flow_mean.begin(), none.flow_mean.end()), 0.0f);
  EXPECT_NEAR(none.history[1], 0.5 * (1 - std::exp(-1.0)), 1e-6);

  BlindPilot blind_again;
  Recorder reading;  // an observer that reads them (a recording) has them
  const Recorder seen = flown(blind_again, reading);
  EXPECT_GT(*std::max_element(seen.flow_mean.begin(), seen.flow_mean.end()), 0.0f);
  EXPECT_EQ(seen.history, none.history);

  ConstantPilot sighted(0.5);  // as a pilot that reads them has them
  BlindRecorder blind_rec_again;
  EXPECT_GT(flown(sighted, blind_rec_again).flow_mean.back(), 0.0f);
}

}  // namespace
}  // namespace forestpilot
