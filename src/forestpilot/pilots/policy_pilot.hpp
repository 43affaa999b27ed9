// A learned policy as a pilot, whatever its format (learning/policy.hpp): it sees the frame and
// the feature vector, and the loop computes the visual features only for a policy that reads them.
// A policy flies only the feature layout and the camera it was trained with: flow features are in
// pixels per frame, so another camera is a silently wrong policy.
#pragma once

#include <memory>
#include <string>

#include "forestpilot/control/pilot.hpp"
#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/policy.hpp"

namespace forestpilot {

// Running a policy with another camera than its own.
class CameraMismatch : public Error {
 public:
  using Error::Error;
};

// Checks that `policy` was trained for `layout` and `camera`. A layout mismatch is an Error; a
// camera mismatch is a CameraMismatch naming both cameras, unless `allow_camera_mismatch`, when
// the returned text says what differs (empty when nothing does; a policy of unknown camera says
// so). `what` names the policy in messages.
std::string check_policy(const Policy& policy, const FeatureLayout& layout,
                         const CameraSpec& camera, bool allow_camera_mismatch,
                         const std::string& what);

class PolicyPilot : public Pilot {
 public:
  // Throws as check_policy() does; the caller tells the user what check_policy() returns.
  PolicyPilot(std::shared_ptr<const Policy> policy, const FeatureLayout& layout,
              const CameraSpec& camera, bool allow_camera_mismatch, std::string name = "policy");
  // The policy's command; a policy that sees the previous frame gets this segment's last one.
  double decide(const PilotInput& input) override {
    const double u = policy_->predict({.frame = input.observation.frame,
                                       .previous_frame = previous_frame_,
                                       .features = input.features});
    if (policy_->sees_previous_frame()) input.observation.frame.copyTo(previous_frame_);
    return u;
  }
  void reset() override { previous_frame_.release(); }
  std::string name() const override { return name_; }
  bool uses_visual_features() const override { return policy_->uses_visual_features(); }
  const Policy& policy() const { return *policy_; }

 private:
  std::shared_ptr<const Policy> policy_;
  std::string name_;
  cv::Mat previous_frame_;  // empty at a segment's start
};

}  // namespace forestpilot
