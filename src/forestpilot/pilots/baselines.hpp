// The baselines of spec/evaluation.md, pilots that need nothing but the feature vector: straight
// flight and an optical-flow balance controller.
#pragma once

#include <string>

#include "forestpilot/control/pilot.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

// Straight flight: always 0 (the lower bound).
class StraightPilot : public Pilot {
 public:
  double decide(const PilotInput&) override { return 0.0; }
  std::string name() const override { return "straight"; }
  bool uses_visual_features() const override { return false; }
};

// The classic insect-inspired reactive controller: steer away from the side with more optical
// flow, u = clamp(gain * (flow_right - flow_left) / (flow_right + flow_left + eps), -1, 1), from
// the feature vector's per-window mean flow magnitudes (windows in the lower two thirds of the
// image). Needs the flow group in the layout.
class FlowBalancePilot : public Pilot {
 public:
  explicit FlowBalancePilot(const FeatureLayout& layout, double gain = 2.0);
  double decide(const PilotInput& input) override;
  std::string name() const override { return "flow-balance"; }

 private:
  FeatureLayout layout_;
  int flow_group_ = -1;
  double gain_;
};

}  // namespace forestpilot
