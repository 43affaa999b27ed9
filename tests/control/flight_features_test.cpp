// Tests src/forestpilot/control/flight_features.cpp.
#include "forestpilot/control/flight_features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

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

TEST(FlightFeatures, WrapAngleRange) {
  EXPECT_DOUBLE_EQ(wrap_angle(M_PI), M_PI);
  EXPECT_NEAR(wrap_angle(-M_PI), M_PI, 1e-15);
  EXPECT_NEAR(wrap_angle(7.0), 7.0 - 2 * M_PI, 1e-15);
  EXPECT_NEAR(wrap_angle(-7.0), -7.0 + 2 * M_PI, 1e-15);
}

}  // namespace
}  // namespace forestpilot
