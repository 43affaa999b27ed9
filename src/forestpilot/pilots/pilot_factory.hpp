// Pilots from a factory: every flight gets its own pilot (pilots keep per-flight memory), made
// from what the flight knows when it starts. Rollouts, evaluation, reproduction and the command
// line take any PilotFactory; none of them knows which kind of pilot it flies.
//
//     PilotFactory p = policy_pilot_factory(load_policy("policy-3.json"), false, "policy-3");
//     PilotFactory b = baseline_pilot_factory("flow-balance");
//
// The simulated expert is made by the rollout itself (it reads the simulator): an empty factory
// means "the expert flies" there.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "forestpilot/control/pilot.hpp"
#include "forestpilot/core/camera.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

// What a flight tells the factory of its pilot.
struct PilotContext {
  const FeatureLayout& layout;  // the run's feature vector
  const CameraSpec& camera;     // the vehicle's camera
};

using PilotFactory = std::function<std::unique_ptr<Pilot>(const PilotContext&)>;

// A learned policy of any format; its layout and camera are checked against the flight's
// (policy_pilot.hpp: CameraMismatch unless allowed).
PilotFactory policy_pilot_factory(std::shared_ptr<const Policy> policy, bool allow_camera_mismatch,
                                  std::string name);

// "straight" or "flow-balance"; throws forestpilot::Error naming the choices otherwise.
PilotFactory baseline_pilot_factory(const std::string& name);
std::vector<std::string> baseline_names();

}  // namespace forestpilot
