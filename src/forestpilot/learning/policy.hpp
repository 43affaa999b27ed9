// A policy: what a Learner produces and a pilot flies. Nothing above `learning` assumes it is
// linear.
//
// A policy file is a JSON object that names its format and version, the feature layout and the
// camera it was trained with: {"format": "forestpilot-linear-model", "version": 2, "layout": ...,
// "camera": {"width", "height", "rate_hz", "hfov_deg"}, ...}. load_policy() reads the format and
// hands the file to the loader registered for it; the grouped ridge regression's linear model
// (linear_model.hpp) is registered from the start, a new learner registers its own format.
//
//     std::shared_ptr<const Policy> p = load_policy("runs/park/policy-3.json");
//     double u = p->predict({.frame = bgr, .features = x});  // [-1, 1]
//     if (auto* a = p->attribution()) a->contributions(x, out);  // linear models only
//
// A policy reads the feature vector (the linear model, the trees), the camera frame (a network on
// pixels, deep/), or both; uses_visual_features() and sees_frame() say which, so that the control
// loop computes the 6099 features only for a policy that reads them, and a data source decodes
// stored frames only for one that sees them.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

struct PolicyInfo {
  std::string format;                // e.g. "forestpilot-linear-model"
  int version = 0;                   // of the file format
  FeatureLayout layout;              // the feature vector it reads
  std::optional<CameraSpec> camera;  // the camera it was trained with; unknown in old files
  std::string source;                // file it was loaded from ("" when built in memory)
};

// A capability some policies offer: how much each feature adds to the command. The report's
// per-window contribution figures use it; a policy without it gets none.
class FeatureAttribution {
 public:
  virtual ~FeatureAttribution() = default;
  // out[i] = feature i's share of the unclipped command for `features`; the shares plus
  // offset() sum to that command. Both spans have layout().dim() values.
  virtual void contributions(std::span<const float> features, std::span<double> out) const = 0;
  virtual double offset() const = 0;
};

struct PolicyInput;

// A capability of policies on pixels: where in the frame the command comes from. The report shows
// it over the frame beside the command lines.
class FrameSaliency {
 public:
  virtual ~FrameSaliency() = default;
  // |d command / d pixel| for one step, at the frame's size (CV_32F, one channel).
  virtual cv::Mat saliency(const PolicyInput& input) const = 0;
};

// What a policy is shown at one control step.
struct PolicyInput {
  // The camera frame: 8-bit BGR at the size of the policy's camera (info().camera). A policy that
  // does not see it (sees_frame() false) ignores it, and it may be empty.
  cv::Mat frame{};
  // The frame of the previous control step in the same flight segment, for a policy that
  // sees_previous_frame(); empty at a segment's first step (the policy then reads `frame` again).
  cv::Mat previous_frame{};
  // The feature vector, of info().layout. Its visual groups are current only when the caller
  // computed them: the control loop does for a policy that uses_visual_features().
  std::span<const float> features{};
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual const PolicyInfo& info() const = 0;
  // Lateral command in [-1, 1] for one control step (positive = left). Safe to call from several
  // threads at once. A policy on features allocates nothing.
  virtual double predict(const PolicyInput& input) const = 0;
  // True when predict() reads the visual groups of the features (the paper's 6099).
  virtual bool uses_visual_features() const { return true; }
  // True when predict() reads the camera frame.
  virtual bool sees_frame() const { return false; }
  // True when predict() also reads PolicyInput::previous_frame (motion between two frames).
  virtual bool sees_previous_frame() const { return false; }
  // Per-feature contributions, when the format offers them; null otherwise.
  virtual const FeatureAttribution* attribution() const { return nullptr; }
  // Gradient saliency over the frame, when the format offers it; null otherwise.
  virtual const FrameSaliency* frame_saliency() const { return nullptr; }
};

// Makes a policy from a parsed policy file of its format; `path` names the file in errors.
using PolicyLoader = std::function<std::shared_ptr<const Policy>(const nlohmann::json& file,
                                                                 const std::string& path)>;

// Registers (or replaces) the loader of `format`. Thread-safe.
void register_policy_format(const std::string& format, PolicyLoader loader);

// A policy file that is not JSON but an archive (a TorchScript zip) starts with `magic`; `header`
// reads its JSON header (which names the format, as a JSON file does), and load_policy() hands
// header and path to the format's loader. Registers (or replaces) the reader of `magic`.
using PolicyArchiveReader = std::function<nlohmann::json(const std::string& path)>;
void register_policy_archive(const std::string& magic, PolicyArchiveReader header);
// The formats load_policy() knows, sorted.
std::vector<std::string> policy_formats();

// Writes a policy file (any format's JSON; `indent` as nlohmann::json::dump). Throws
// forestpilot::Error naming the file when it cannot be opened or written (disk full).
void write_policy_file(const std::string& path, const nlohmann::json& file, int indent = -1);

// Loads a policy file through the loader of its format. Errors (forestpilot::Error, naming the
// file and what to do): missing file, not JSON nor a registered archive, no or unknown format
// (naming the known ones), and what the loader finds (wrong sizes, non-finite numbers, unsupported
// version).
std::shared_ptr<const Policy> load_policy(const std::string& path);

}  // namespace forestpilot
