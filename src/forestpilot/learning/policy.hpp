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
//     double u = p->predict(features);                  // [-1, 1], allocates nothing
//     if (auto* a = p->attribution()) a->contributions(features, out);  // linear models only
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json_fwd.hpp>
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

class Policy {
 public:
  virtual ~Policy() = default;
  virtual const PolicyInfo& info() const = 0;
  // Lateral command in [-1, 1] for one feature vector of info().layout (positive = left). Safe to
  // call from several threads at once; allocates nothing.
  virtual double predict(std::span<const float> features) const = 0;
  // Per-feature contributions, when the format offers them; null otherwise.
  virtual const FeatureAttribution* attribution() const { return nullptr; }
};

// Makes a policy from a parsed policy file of its format; `path` names the file in errors.
using PolicyLoader = std::function<std::shared_ptr<const Policy>(const nlohmann::json& file,
                                                                 const std::string& path)>;

// Registers (or replaces) the loader of `format`. Thread-safe.
void register_policy_format(const std::string& format, PolicyLoader loader);
// The formats load_policy() knows, sorted.
std::vector<std::string> policy_formats();

// Writes a policy file (any format's JSON; `indent` as nlohmann::json::dump). Throws
// forestpilot::Error naming the file when it cannot be opened or written (disk full).
void write_policy_file(const std::string& path, const nlohmann::json& file, int indent = -1);

// Loads a policy file through the loader of its format. Errors (forestpilot::Error, naming the
// file and what to do): missing file, not JSON, no or unknown format (naming the known ones), and
// what the loader finds (wrong sizes, non-finite numbers, unsupported version).
std::shared_ptr<const Policy> load_policy(const std::string& path);

}  // namespace forestpilot
