// A vehicle flown at a pace set against the wall clock: the simulator at real time, for a person.
//
// The simulator computes steps as fast as it can (many times real time); a person watching the
// live view, or flying through it, needs the flight in real time. PacedVehicle wraps any vehicle
// and, after each observation, sleeps until the wall clock has caught up with the observation's
// time divided by the pace (1 = real time, 0.5 = half speed). A step slower than the pace is not
// caught up later: the pace restarts from it, so a pause (a slow renderer) never makes the flight
// race afterwards.
#pragma once

#include <chrono>

#include "forestpilot/control/vehicle.hpp"

namespace forestpilot {

class PacedVehicle : public Vehicle {
 public:
  // `pace` > 0: simulated seconds per wall-clock second; 0 or less: no pacing.
  PacedVehicle(Vehicle& inner, double pace) : inner_(inner), pace_(pace) {}

  bool next_observation(Observation& obs) override;
  void send_command(double lateral) override { inner_.send_command(lateral); }
  double control_period_s() const override { return inner_.control_period_s(); }
  CameraSpec camera() const override { return inner_.camera(); }
  double now_s() const override { return inner_.now_s(); }
  const GroundTruth* ground_truth() const override { return inner_.ground_truth(); }

 private:
  using Clock = std::chrono::steady_clock;
  Vehicle& inner_;
  double pace_;
  bool started_ = false;
  Clock::time_point wall_origin_{};
  double time_origin_s_ = 0.0;
};

}  // namespace forestpilot
