// A non-linear controller: an ensemble of regression trees on the raw feature vector, and its file.
//
// u = clamp(base + sum over trees of leaf(x), -1, 1), where a tree sends x left at an internal
// node when x[feature] < threshold (float comparison) and right otherwise. The boosted learner
// (boosted_learner.hpp) fits one with XGBoost; flying it needs nothing but this file: the trees are
// walked here, so a drone's program does not link XGBoost.
//
// File format (JSON, docs/model-file.md): {"format": "forestpilot-tree-ensemble", "version": 1,
// "layout", "camera", "base", "trees": [{"feature": [...], "threshold": [...], "left": [...],
// "right": [...], "value": [...]}, ...], "training": {...}}. Node 0 is a tree's root; a leaf has
// feature -1 and its output in "value". Numbers are written shortest-round-trip and the file
// holds no time stamp: the same data give the same file.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/learning/linear_model.hpp"
#include "forestpilot/learning/policy.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

inline constexpr const char* kTreeEnsembleFormat = "forestpilot-tree-ensemble";
inline constexpr int kTreeEnsembleVersion = 1;

struct RegressionTree {
  std::vector<std::int32_t> feature;  // -1 at a leaf
  std::vector<float> threshold;       // internal nodes: left when x < threshold
  std::vector<std::int32_t> left, right;
  std::vector<float> value;  // leaves: the output
  int size() const { return static_cast<int>(feature.size()); }
  // The output of the leaf `x` reaches.
  float leaf(std::span<const float> x) const {
    std::int32_t node = 0;
    while (feature[node] >= 0) node = x[feature[node]] < threshold[node] ? left[node] : right[node];
    return value[node];
  }
};

struct TreeEnsemble {
  explicit TreeEnsemble(FeatureLayout layout_) : layout(std::move(layout_)) {}
  FeatureLayout layout;
  std::optional<CameraSpec> camera;
  double base = 0.0;
  std::vector<RegressionTree> trees;
  TrainingProvenance training;     // lambda_rule unused; split_rule as for ridge
  nlohmann::json learner_options;  // what the learner was run with (rounds, depth, ...)

  // base + the first `trees` trees' outputs, unclipped (all trees when trees < 0).
  double predict_raw(std::span<const float> features, int trees = -1) const;

  nlohmann::json to_json() const;
  // Parses and validates (indices in range, every node reached once from its root, finite
  // numbers, features within the layout); `what` names the source in errors.
  static TreeEnsemble from_json(const nlohmann::json& j, const std::string& what = "model");
  void save(const std::string& path) const;
};

class TreeEnsemblePolicy : public Policy {
 public:
  explicit TreeEnsemblePolicy(TreeEnsemble model, std::string source = "");
  const PolicyInfo& info() const override { return info_; }
  // clamp(base + sum of leaves, -1, 1); allocates nothing.
  double predict(std::span<const float> features) const;
  double predict(const PolicyInput& input) const override { return predict(input.features); }
  const TreeEnsemble& model() const { return model_; }

 private:
  PolicyInfo info_;
  TreeEnsemble model_;
};

}  // namespace forestpilot
