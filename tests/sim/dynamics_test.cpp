// Tests src/forestpilot/sim/dynamics.cpp.
#include "forestpilot/sim/dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace forestpilot::sim {
namespace {

VehicleParams fast_params() {
  VehicleParams p;
  p.latency_s = 0.0;
  p.max_lateral_accel_mps2 = 100.0;  // the limit never binds
  p.lateral_tau_s = 0.4;
  p.max_lateral_speed_mps = 1.2;
  return p;
}

TEST(Dynamics, ParamsValidationNamesTheField) {
  VehicleParams p;
  EXPECT_TRUE(p.is_valid());
  p.lateral_tau_s = -1.0;
  EXPECT_EQ(p.is_valid().message(), "lateral_tau_s must be > 0");
}

TEST(Dynamics, LateralVelocityIsAFirstOrderLag) {
  const VehicleParams p = fast_params();
  VehicleState s;
  push_command(p, s, 1.0);
  step_dynamics(p, s, p.lateral_tau_s);
  EXPECT_NEAR(s.lateral_velocity_mps, 1.2 * (1.0 - std::exp(-1.0)), 1e-9);
  step_dynamics(p, s, 4.0 * p.lateral_tau_s);
  EXPECT_NEAR(s.lateral_velocity_mps, 1.2 * (1.0 - std::exp(-5.0)), 1e-9);
  // forward speed and altitude held, the body moved left
  EXPECT_NEAR(s.x_m, p.forward_speed_mps * 5.0 * p.lateral_tau_s, 1e-9);
  EXPECT_GT(s.y_m, 0.0);
  EXPECT_DOUBLE_EQ(s.z_m, p.altitude_m);
}

TEST(Dynamics, AccelerationLimitBindsAndRollFollowsAcceleration) {
  VehicleParams p = fast_params();
  p.max_lateral_accel_mps2 = 1.0;
  VehicleState s;
  push_command(p, s, 1.0);
  step_dynamics(p, s, 0.2);
  EXPECT_NEAR(s.lateral_velocity_mps, 0.2, 1e-9);  // 1 m/s^2 for 0.2 s
  EXPECT_NEAR(s.lateral_accel_mps2, 1.0, 1e-9);
  // accelerating to the left lowers the left side: negative REP 103 roll
  EXPECT_NEAR(s.roll_rad, -std::atan(1.0 / p.gravity_mps2), 1e-9);
  // once at speed the acceleration and the roll vanish
  step_dynamics(p, s, 20.0);
  EXPECT_NEAR(s.lateral_velocity_mps, 1.2, 1e-6);
  EXPECT_NEAR(s.roll_rad, 0.0, 1e-6);
  // a command to the right rolls the other way
  push_command(p, s, -1.0);
  step_dynamics(p, s, 0.1);
  EXPECT_GT(s.roll_rad, 0.0);
}

TEST(Dynamics, RollStepResponseFollowsTheVelocityLag) {
  const VehicleParams p = fast_params();
  VehicleState s;
  push_command(p, s, 0.5);
  step_dynamics(p, s, 0.3);
  const double a = 0.5 * 1.2 / p.lateral_tau_s * std::exp(-0.3 / p.lateral_tau_s);
  EXPECT_NEAR(s.lateral_accel_mps2, a, 1e-9);
  EXPECT_NEAR(s.roll_rad, -std::atan(a / p.gravity_mps2), 1e-9);
}

TEST(Dynamics, LatencyDelaysTheResponseByTheConfiguredTime) {
  VehicleParams with = fast_params();
  with.latency_s = 0.1;
  with.max_lateral_accel_mps2 = 2.0;
  VehicleParams without = with;
  without.latency_s = 0.0;
  VehicleState a, b;
  push_command(with, a, 0.8);
  // nothing happens before the latency has passed
  step_dynamics(with, a, 0.0999);
  EXPECT_EQ(a.lateral_velocity_mps, 0.0);
  step_dynamics(with, a, 0.0001);
  push_command(without, b, 0.8);
  const double dt = 0.01;
  for (int i = 0; i < 100; ++i) {
    step_dynamics(with, a, dt);
    step_dynamics(without, b, dt);
    EXPECT_NEAR(a.lateral_velocity_mps, b.lateral_velocity_mps, 1e-9) << i;
    EXPECT_NEAR(a.roll_rad, b.roll_rad, 1e-9) << i;
  }
}

TEST(Dynamics, CopiedStatePredictsExactly) {
  const VehicleParams p;
  VehicleState s;
  push_command(p, s, 0.6);
  step_dynamics(p, s, 0.05);
  push_command(p, s, -0.3);  // still pending inside the latency
  VehicleState plan = s;
  step_dynamics(p, plan, 1.0);
  for (int i = 0; i < 200; ++i) step_dynamics(p, s, 0.005);
  EXPECT_NEAR(plan.y_m, s.y_m, 1e-9);
  EXPECT_NEAR(plan.lateral_velocity_mps, s.lateral_velocity_mps, 1e-9);
  EXPECT_EQ(plan.pending.size, 0);
  EXPECT_DOUBLE_EQ(plan.applied_command, -0.3);
}

TEST(Dynamics, YawDriftRateIsIntegrated) {
  const VehicleParams p;
  VehicleState s;
  s.yaw_rate_radps = 0.02;
  step_dynamics(p, s, 2.0);
  EXPECT_NEAR(s.yaw_rad, 0.04, 1e-12);
  EXPECT_GT(s.y_m, 0.0);  // heading turned left, so did the path
}

}  // namespace
}  // namespace forestpilot::sim
