#include "forestpilot/pilots/policy_pilot.hpp"

namespace forestpilot {

std::string check_policy(const Policy& policy, const FeatureLayout& layout,
                         const CameraSpec& camera, bool allow_camera_mismatch,
                         const std::string& what) {
  const PolicyInfo& info = policy.info();
  if (!(info.layout == layout))
    throw Error(what + ": the policy was trained for " + info.layout.describe() +
                " but this flight extracts " + layout.describe() +
                "; fly with the policy's grid and groups or retrain it");
  if (!info.camera)
    return what +
           ": the policy file does not say which camera it was trained with (an older "
           "file); not checked against the vehicle's " +
           camera.str();
  if (same_camera(*info.camera, camera)) return {};
  const std::string both = what + ": the policy was trained with a camera of " +
                           info.camera->str() + " but the vehicle's camera is " + camera.str();
  if (!allow_camera_mismatch)
    throw CameraMismatch(both +
                         "; fly it with the camera it was trained with, retrain it on this "
                         "camera, or pass --allow-camera-mismatch to fly it anyway");
  return both + " (flown anyway: --allow-camera-mismatch)";
}

PolicyPilot::PolicyPilot(std::shared_ptr<const Policy> policy, const FeatureLayout& layout,
                         const CameraSpec& camera, bool allow_camera_mismatch, std::string name)
    : policy_(std::move(policy)), name_(std::move(name)) {
  check_policy(*policy_, layout, camera, allow_camera_mismatch, name_);
}

}  // namespace forestpilot
