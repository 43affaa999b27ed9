// The pilot interface: turns what it may see into a lateral command.
//
// Pilots are the learned linear policy (sees the feature vector only), the simulated expert (may
// read the simulator's ground truth it holds itself), and a person. A pilot never commands the
// vehicle directly: the controller asks it, then sends the command.
#pragma once

#include <span>
#include <string>

#include "forestpilot/core/types.hpp"

namespace forestpilot {

// What a pilot is shown at one control step.
struct PilotInput {
  const Observation& observation;   // the frame and navdata of this step
  std::span<const float> features;  // the full feature vector of this frame (layout of the run)
  double executed_command = 0.0;    // the command the vehicle executed at the previous step
};

class Pilot {
 public:
  virtual ~Pilot() = default;

  // Lateral command in [-1, 1] for this step (positive = left).
  virtual double decide(const PilotInput& input) = 0;

  // Called at the start of every flight segment (after a respawn too): forget per-flight memory.
  virtual void reset() {}

  // Short name for logs and reports ("expert", "policy", "straight").
  virtual std::string name() const = 0;
};

}  // namespace forestpilot
