// The vehicle interface: the first and last link of the spine
//
//     vehicle --frame, imu--> feature extractor --feature vector--> policy --lateral command-->
//     vehicle
//
// The embedded simulator is one Vehicle; real drones (AR.Drone 2.0, Tello, ROS) and recorded
// flights replayed are others. The controller code cannot tell which one it flies.
#pragma once

#include "forestpilot/control/ground_truth.hpp"
#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/types.hpp"

namespace forestpilot {

class Vehicle {
 public:
  virtual ~Vehicle() = default;

  // Advances to the next control step and fills `obs` with the latest camera frame and navdata.
  // `obs.frame` may share a buffer the vehicle reuses on the next call: copy it to keep it.
  // Returns false when the vehicle can fly no further (end of a recording, link lost after
  // retries); a real drone that cannot be reached throws forestpilot::Error naming it.
  virtual bool next_observation(Observation& obs) = 0;

  // Sends a lateral velocity command in [-1, 1], positive = left, 1 = full lateral speed. It takes
  // effect after the vehicle's own latency; it holds until the next command.
  virtual void send_command(double lateral) = 0;

  // Nominal period of the control loop (s): the time between two next_observation() steps. The
  // loop uses the measured times of the observations; this is the first step's and the plan's.
  virtual double control_period_s() const = 0;

  // The camera the frames come from; a policy flies only the camera it was trained with.
  virtual CameraSpec camera() const = 0;

  // The vehicle's clock now (s), the clock of Observation::time_s. The simulator's stands still
  // between steps (simulated time: a slow step is never late); a real drone's is the wall clock,
  // so a step that took too long shows here (FlightOptions::stall_timeout_s).
  virtual double now_s() const = 0;

  // Ground truth when the vehicle has it (the simulator); null for a real drone.
  virtual const GroundTruth* ground_truth() const { return nullptr; }
};

}  // namespace forestpilot
