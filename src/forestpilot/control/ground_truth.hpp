// What a vehicle knows about itself that a camera and navdata do not tell: ground truth.
//
// The simulator supplies it (pose, distance along the reference line, collisions); a real drone
// does not (Vehicle::ground_truth() is null). Recordings store it when there is one; evaluation
// metrics need it. Pilots that fly real drones never read it.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

namespace forestpilot {

struct PoseTruth {
  double x_m = 0.0;  // world frame (REP 103: x forward, y left)
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double lateral_velocity_mps = 0.0;  // body y, positive to the left
  double roll_rad = 0.0;
};

// A collision of the last control step.
struct ContactTruth {
  std::int64_t obstacle_id = -1;
  std::string_view kind;  // "tree", "branch", ... (static storage)
};

class GroundTruth {
 public:
  virtual ~GroundTruth() = default;
  virtual PoseTruth pose() const = 0;
  // Distance flown along the reference direction (m); respawn jumps are not counted.
  virtual double distance_flown_m() const = 0;
  virtual std::span<const ContactTruth> contacts_last_step() const = 0;
};

}  // namespace forestpilot
