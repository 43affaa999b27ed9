#include "forestpilot/pilots/pilot_factory.hpp"

#include "forestpilot/core/error.hpp"
#include "forestpilot/pilots/baselines.hpp"
#include "forestpilot/pilots/policy_pilot.hpp"

namespace forestpilot {

PilotFactory policy_pilot_factory(std::shared_ptr<const Policy> policy, bool allow_camera_mismatch,
                                  std::string name) {
  if (!policy) throw Error(name + ": no policy given");
  return [policy = std::move(policy), allow_camera_mismatch,
          name = std::move(name)](const PilotContext& c) -> std::unique_ptr<Pilot> {
    return std::make_unique<PolicyPilot>(policy, c.layout, c.camera, allow_camera_mismatch, name);
  };
}

PilotFactory baseline_pilot_factory(const std::string& name) {
  if (name == "straight")
    return [](const PilotContext&) -> std::unique_ptr<Pilot> {
      return std::make_unique<StraightPilot>();
    };
  if (name == "flow-balance")
    return [](const PilotContext& c) -> std::unique_ptr<Pilot> {
      return std::make_unique<FlowBalancePilot>(c.layout);
    };
  throw Error("unknown baseline pilot '" + name + "'; choose straight or flow-balance");
}

std::vector<std::string> baseline_names() {
  return {"straight", "flow-balance"};
}

}  // namespace forestpilot
