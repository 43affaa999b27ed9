// The linear controller and its file.
//
// A LinearModel is what training produces: the feature layout it was trained for, the
// normalization, the weights and bias in normalized coordinates (u = w^T z + b), lambda and what it
// was trained on. A LinearPolicy is its run-time form: normalization folded into one weight vector
// and a bias, u = clamp(w'^T x + b', -1, 1) with w'_i = w_i / scale_i, b' = b - w'^T mean, one dot
// product per frame.
//
// File format (JSON, docs/model-file.md): {"format": "forestpilot-linear-model", "version": 2,
// "layout", "camera", "normalization": {"mean", "scale"}, "weights", "bias", "lambda",
// "training": {...}}. Version 1 files (no camera) still load, with the camera unknown.
// Numbers are written shortest-round-trip, so a model saved and loaded predicts the same bits; the
// file holds no time stamp, so training the same data twice gives the same file.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/learning/normalization.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

inline constexpr const char* kLinearModelFormat = "forestpilot-linear-model";
inline constexpr int kLinearModelVersion = 2;

// What a model was trained on.
struct TrainingProvenance {
  std::vector<std::string> sources;  // database or CSV files, as given
  std::int64_t samples = 0;
  std::int64_t heldout_samples = 0;
  int flights = 0;
  int heldout_flights = 0;
  std::vector<int> iterations;  // DAgger iterations of the data (empty when unknown)
  std::string split_rule;       // how held-out data was chosen
  std::string lambda_rule;      // "held-out grid", "fixed", ...
  double heldout_mse = 0.0;     // NaN when there was no held-out data
  double train_mse = 0.0;
};

// The "training" object of a policy file, and back (missing fields take their defaults).
nlohmann::json provenance_to_json(const TrainingProvenance& training);
TrainingProvenance provenance_from_json(const nlohmann::json& j);

struct LinearModel {
  FeatureLayout layout;
  Normalization normalization;
  Eigen::VectorXd weights;  // normalized coordinates, size layout.dim()
  double bias = 0.0;
  double lambda = 0.0;
  TrainingProvenance training;
  std::optional<CameraSpec> camera;  // the camera of the training data (unknown: not checked)

  // u = w^T z + b (unclipped) on one raw feature vector, the slow reference form.
  double predict_normalized(std::span<const float> features) const;

  nlohmann::json to_json() const;
  // Parses and validates (sizes against the layout, finite numbers); `what` names the source.
  static LinearModel from_json(const nlohmann::json& j, const std::string& what = "model");

  void save(const std::string& path) const;
  // Loads `path`; when `expected` is given, a model for another layout is an Error that names the
  // file, both layouts and what to do.
  static LinearModel load(const std::string& path, const FeatureLayout* expected = nullptr);
};

class LinearPolicy : public Policy, public FeatureAttribution {
 public:
  // `source` names the file the model came from, if any, and `version` its format version.
  explicit LinearPolicy(const LinearModel& model, std::string source = "",
                        int version = kLinearModelVersion);

  // w'^T x + b', unclipped; x has layout().dim() values. Allocates nothing.
  double predict_raw(std::span<const float> features) const;
  // The lateral command: clamp(w'^T x + b', -1, 1) (NaN input gives 0, see clamp_command).
  double predict(std::span<const float> features) const;
  double predict(const PolicyInput& input) const override { return predict(input.features); }

  const PolicyInfo& info() const override { return info_; }
  const FeatureAttribution* attribution() const override { return this; }
  // Relative to the training mean: out[i] = w_i (x_i - m_i) / s_i; offset() = b, the command
  // of the mean frame.
  void contributions(std::span<const float> features, std::span<double> out) const override;
  double offset() const override { return normalized_bias_; }

  const FeatureLayout& layout() const { return info_.layout; }
  const std::vector<double>& weights() const { return weights_; }
  double bias() const { return bias_; }

 private:
  PolicyInfo info_;
  std::vector<double> weights_;
  double bias_ = 0.0;
  std::vector<double> mean_;  // the normalization's mean (contributions only)
  double normalized_bias_ = 0.0;
};

}  // namespace forestpilot
