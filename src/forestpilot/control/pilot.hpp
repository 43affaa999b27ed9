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
  const Observation& observation;  // the frame and navdata of this step
  // The full feature vector of this frame (layout of the run). Its visual groups and memory are
  // computed only when a pilot, the monitor or the observer of the flight uses them
  // (uses_visual_features()); otherwise they are zero, and the flight groups alone are current.
  std::span<const float> features;
  double executed_command = 0.0;  // the command the vehicle executed at the previous step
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

  // True when decide() reads the visual groups of PilotInput::features (the paper's 6099
  // features: a linear or tree policy, the flow balance). A pilot that sees the frame, the flight
  // features or the ground truth only (the expert, a person, a network on pixels) says false, and
  // the loop spares the extractor for it.
  virtual bool uses_visual_features() const { return true; }
};

}  // namespace forestpilot
