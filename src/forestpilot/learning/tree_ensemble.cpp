#include "forestpilot/learning/tree_ensemble.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <fstream>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

template <typename T>
nlohmann::json to_array(const std::vector<T>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const T& x : v) a.push_back(x);
  return a;
}

// One tree from its JSON object; checks sizes, indices and that every node hangs from node 0
// exactly once (children after their parent, so the walk always ends).
RegressionTree read_tree(const nlohmann::json& j, int dim, const std::string& what) {
  RegressionTree t;
  t.feature = j.at("feature").get<std::vector<std::int32_t>>();
  t.threshold = j.at("threshold").get<std::vector<float>>();
  t.left = j.at("left").get<std::vector<std::int32_t>>();
  t.right = j.at("right").get<std::vector<std::int32_t>>();
  t.value = j.at("value").get<std::vector<float>>();
  const std::size_t n = t.feature.size();
  if (n == 0 || t.threshold.size() != n || t.left.size() != n || t.right.size() != n ||
      t.value.size() != n)
    throw Error(what +
                ": feature, threshold, left, right and value must be non-empty and of "
                "one length");
  std::vector<int> parents(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto node = static_cast<std::int32_t>(i);
    if (!std::isfinite(t.threshold[i]) || !std::isfinite(t.value[i]))
      throw Error(what + ": node " + std::to_string(i) + " holds a non-finite number");
    if (t.feature[i] < 0) continue;  // a leaf
    if (t.feature[i] >= dim)
      throw Error(what + ": node " + std::to_string(i) + " splits on feature " +
                  std::to_string(t.feature[i]) + ", outside the layout's " + std::to_string(dim));
    for (const std::int32_t child : {t.left[i], t.right[i]}) {
      if (child <= node || child >= static_cast<std::int32_t>(n))
        throw Error(what + ": node " + std::to_string(i) + " has child " + std::to_string(child) +
                    "; children come after their parent and within the tree");
      ++parents[child];
    }
  }
  for (std::size_t i = 1; i < n; ++i)
    if (parents[i] != 1)
      throw Error(what + ": node " + std::to_string(i) + " is reached " +
                  std::to_string(parents[i]) + " times from the root (once expected)");
  return t;
}

}  // namespace

double TreeEnsemble::predict_raw(std::span<const float> features, int count) const {
  const std::size_t n = count < 0 ? trees.size() : std::min<std::size_t>(count, trees.size());
  double u = base;
  for (std::size_t i = 0; i < n; ++i) u += trees[i].leaf(features);
  return u;
}

nlohmann::json TreeEnsemble::to_json() const {
  nlohmann::json t = nlohmann::json::array();
  for (const RegressionTree& tree : trees)
    t.push_back({{"feature", to_array(tree.feature)},
                 {"threshold", to_array(tree.threshold)},
                 {"left", to_array(tree.left)},
                 {"right", to_array(tree.right)},
                 {"value", to_array(tree.value)}});
  return {{"format", kTreeEnsembleFormat},
          {"version", kTreeEnsembleVersion},
          {"layout", layout.to_json()},
          {"camera", camera ? camera_to_json(*camera) : nlohmann::json()},
          {"base", base},
          {"trees", t},
          {"learner", learner_options},
          {"training", provenance_to_json(training)}};
}

TreeEnsemble TreeEnsemble::from_json(const nlohmann::json& j, const std::string& what) {
  try {
    if (!j.is_object() || !j.contains("format") || j.at("format") != kTreeEnsembleFormat)
      throw Error(what + ": not a forestpilot tree ensemble (no \"format\": \"" +
                  std::string(kTreeEnsembleFormat) + "\"); pass a file written by a learner");
    const int version = j.at("version").get<int>();
    if (version != kTreeEnsembleVersion)
      throw Error(what + ": tree ensemble version " + std::to_string(version) +
                  " is not supported (this forestpilot reads version " +
                  std::to_string(kTreeEnsembleVersion) + "); retrain the model with this version");
    TreeEnsemble m(FeatureLayout::from_json(j.at("layout"), what + ": layout"));
    if (!j.at("camera").is_null()) m.camera = camera_from_json(j.at("camera"), what + ": camera");
    if (!j.at("base").is_number() || !std::isfinite(j.at("base").get<double>()))
      throw Error(what + ": 'base' is not a finite number");
    m.base = j.at("base").get<double>();
    const auto& trees = j.at("trees");
    if (!trees.is_array()) throw Error(what + ": 'trees' is not an array");
    for (std::size_t i = 0; i < trees.size(); ++i)
      m.trees.push_back(
          read_tree(trees[i], m.layout.dim(), what + ": trees[" + std::to_string(i) + "]"));
    m.learner_options = j.value("learner", nlohmann::json::object());
    if (j.contains("training")) m.training = provenance_from_json(j.at("training"));
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": malformed tree ensemble file (" + e.what() + "); retrain the model");
  }
}

void TreeEnsemble::save(const std::string& path) const {
  write_policy_file(path, to_json());
}

TreeEnsemblePolicy::TreeEnsemblePolicy(TreeEnsemble model, std::string source)
    : info_{kTreeEnsembleFormat, kTreeEnsembleVersion, model.layout, model.camera,
            std::move(source)},
      model_(std::move(model)) {}

double TreeEnsemblePolicy::predict(std::span<const float> features) const {
  assert(static_cast<int>(features.size()) == info_.layout.dim());
  return std::clamp(model_.predict_raw(features), -1.0, 1.0);
}

}  // namespace forestpilot
