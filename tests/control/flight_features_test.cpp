// Tests src/forestpilot/control/flight_features.cpp.
#include "forestpilot/control/flight_features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "forestpilot/vision/feature_extractor.hpp"

namespace forestpilot {
namespace {

TEST(FlightFeatures, CommandHistoryFollowsTimeConstantsOnAStep) {
  const auto layout = FeatureLayout::paper(2, 1);
  FlightFeatures ff(layout);
  const double dt = 0.1;
  // a unit step held for t seconds gives 1 - exp(-t / tau) for every average
  for (int step = 1; step <= 64; ++step) {
    ff.update(1.0, dt);
    const double t = step * dt;
    for (int k = 0; k < kCommandHistorySize; ++k)
      ASSERT_NEAR(ff.history()[k], 1.0 - std::exp(-t / kCommandTimeConstants_s[k]), 1e-12);
  }
  // at t = tau each average is at 1 - 1/e of the step
  ff.reset();
  for (int step = 0; step < 8; ++step) ff.update(1.0, dt);
  EXPECT_NEAR(ff.history()[3], 1.0 - std::exp(-1.0), 1e-12);  // tau = 0.8 s
  EXPECT_LT(ff.history()[6], ff.history()[5]);
}

TEST(FlightFeatures, WritesDriftAndWrappedYawInTheirPlace) {
  const auto layout = FeatureLayout::paper(2, 1);
  FlightFeatures ff(layout);
  ff.update(-0.5, 0.1);
  Observation obs;
  obs.imu.lateral_velocity_mps = 0.7;
  obs.imu.yaw_rad = 3.0;
  obs.reference_yaw_rad = -3.0;  // 6 rad apart: wraps to 6 - 2 pi
  std::vector<float> v(layout.dim(), 0.0f);
  ff.write(obs, v);
  EXPECT_FLOAT_EQ(v[116], static_cast<float>(-0.5 * (1 - std::exp(-1.0))));
  EXPECT_FLOAT_EQ(v[123], 0.7f);
  EXPECT_NEAR(v[124], 6.0 - 2 * M_PI, 1e-6);
}

FeatureLayout lookahead_layout(double lookahead_s) {
  FeatureOptions o;
  o.grid_x = 2;
  o.grid_y = 1;
  o.lookahead_s = lookahead_s;
  return o.layout();
}

TEST(FlightFeatures, LatencyCompensationAdvancesTheHistoryHoldingTheLastCommand) {
  const FeatureLayout layout = lookahead_layout(0.1);
  ASSERT_EQ(layout.dim(), FeatureLayout::paper(2, 1).dim() + kCommandHistorySize + 1);
  const int ahead = layout.offset(layout.find_group("ahead_command_history_0.1s"));
  FlightFeatures ff(layout);
  ff.update(0.2, 0.1);
  ff.update(-0.6, 0.1);
  Observation obs;
  std::vector<float> v(layout.dim(), 0.0f);
  ff.write(obs, v);
  // the same averages after 0.1 s more of -0.6: what a second FlightFeatures computes
  FlightFeatures later(FeatureLayout::paper(2, 1));
  later.update(0.2, 0.1);
  later.update(-0.6, 0.1);
  later.update(-0.6, 0.1);
  for (int k = 0; k < kCommandHistorySize; ++k)
    EXPECT_NEAR(v[ahead + k], later.history()[k], 1e-6) << k;
  // the paper's own history is untouched
  const int now = layout.offset(layout.find_group(kCommandHistory));
  for (int k = 0; k < kCommandHistorySize; ++k)
    EXPECT_FLOAT_EQ(v[now + k], static_cast<float>(ff.history()[k]));
}

TEST(FlightFeatures, LatencyCompensationExtrapolatesTheDriftAtItsRate) {
  const FeatureLayout layout = lookahead_layout(0.25);
  const int ahead = layout.offset(layout.find_group("ahead_drift_0.25s"));
  FlightFeatures ff(layout);
  Observation obs;
  std::vector<float> v(layout.dim(), 0.0f);
  // a drift growing at 2 m/s^2, sampled at 30 Hz for 2 s: the rate's average converges to 2
  const double dt = 1.0 / 30.0;
  double drift = 0.0;
  ff.observe_drift(drift, 0.0);
  for (int i = 0; i < 60; ++i) {
    drift += 2.0 * dt;
    ff.observe_drift(drift, dt);
  }
  obs.imu.lateral_velocity_mps = drift;
  ff.write(obs, v);
  EXPECT_NEAR(v[ahead], drift + 0.25 * 2.0, 1e-3);
  // a new segment forgets the rate: no extrapolation from the first reading
  ff.reset();
  ff.observe_drift(1.0, 0.0);
  obs.imu.lateral_velocity_mps = 1.0;
  ff.write(obs, v);
  EXPECT_FLOAT_EQ(v[ahead], 1.0f);
}

TEST(FlightFeatures, WithoutLookaheadNothingMoreIsWritten) {
  const auto layout = FeatureLayout::paper(2, 1);
  FlightFeatures ff(layout);
  ff.observe_drift(1.0, 0.1);  // no ahead group: ignored
  ff.update(0.3, 0.1);
  Observation obs;
  std::vector<float> v(layout.dim(), -7.0f);
  ff.write(obs, v);
  EXPECT_FLOAT_EQ(v[0], -7.0f);  // visual part untouched
  EXPECT_EQ(layout.find_group("ahead_drift_0.1s"), -1);
}

TEST(FlightFeatures, WrapAngleRange) {
  EXPECT_DOUBLE_EQ(wrap_angle(M_PI), M_PI);
  EXPECT_NEAR(wrap_angle(-M_PI), M_PI, 1e-15);
  EXPECT_NEAR(wrap_angle(7.0), 7.0 - 2 * M_PI, 1e-15);
  EXPECT_NEAR(wrap_angle(-7.0), -7.0 + 2 * M_PI, 1e-15);
}

}  // namespace
}  // namespace forestpilot
