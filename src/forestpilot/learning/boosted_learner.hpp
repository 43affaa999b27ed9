// A non-linear learner on the same features: gradient-boosted regression trees (XGBoost's hist
// method, Debian's libxgboost-dev), trained inside DAgger through the Learner interface.
//
//     auto boosted = make_learner("boosted", {{"rounds", 300}, {"depth", 6}});
//     FitSummary s = boosted->fit(dataset, "policy-3.json", progress);   // a tree ensemble file
//
// The number of trees is chosen like ridge's lambda: trees are grown on the training flights
// (HeldoutSplit, trainer.hpp), up to `rounds` or until `patience` trees in a row did not lower
// the held-out squared error; the smallest prefix within 0.1% of the least error wins, and the
// ensemble of that size is refit on every sample. The file is a TreeEnsemble
// (tree_ensemble.hpp): flying it needs no XGBoost.
//
// Deterministic: row and column sampling follow `seed`, and XGBoost runs on `threads` threads of
// its own whatever the caller's thread count, so the same data and options give the same file
// byte for byte. Under MPI rank 0 fits alone and broadcasts the summary.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/learning/learner.hpp"
#include "forestpilot/learning/tree_ensemble.hpp"

namespace forestpilot {

struct BoostedOptions {
  int rounds = 300;               // most trees; fewer when the held-out error says so
  int depth = 6;                  // of each tree
  double eta = 0.1;               // shrinkage of each tree's leaves
  double subsample = 0.8;         // share of the rows each tree sees
  double colsample = 0.5;         // share of the features each tree may split on
  double min_child_weight = 5.0;  // least samples (squared loss: Hessian sum) in a leaf
  double l2 = 1.0;                // L2 penalty on leaf values (XGBoost's lambda)
  int max_bin = 256;              // histogram bins per feature
  std::uint64_t seed = 0;
  int patience =
      30;           // stop growing after this many trees without a better held-out error (0: never)
  int threads = 2;  // XGBoost's own; the model does not depend on the caller's --threads
  double heldout_fraction = TrainerOptions{}.heldout_fraction;
  int single_flight_blocks = TrainerOptions{}.single_flight_blocks;

  // From a learner's JSON options (make_learner("boosted", ...)); every field is optional.
  // Throws forestpilot::Error naming an unknown key or a value out of range.
  static BoostedOptions from_json(const nlohmann::json& j);
  // Everything but `threads`, which does not change the model (the file and a run's fingerprint).
  nlohmann::json to_json() const;
};

struct BoostedFit {
  TreeEnsemble model;
  FitSummary summary;  // policy_path empty
};

class BoostedLearner : public Learner {
 public:
  explicit BoostedLearner(BoostedOptions options = {});
  std::string name() const override { return "boosted"; }
  nlohmann::json fingerprint() const override;
  using Learner::fit;
  FitSummary fit(const Dataset& data, const std::string& policy_path, const ProgressFn& progress,
                 const Team& team) const override;
  // The model itself, not written, in this process. Throws forestpilot::Error on data without a
  // labelled sample and on what XGBoost reports.
  BoostedFit fit_model(const Dataset& data, const ProgressFn& progress = {}) const;
  const BoostedOptions& options() const { return options_; }

 private:
  BoostedOptions options_;
};

// The trees of an XGBoost model saved as JSON (XGBoosterSaveModelToBuffer with {"format":
// "json"}; XGBoost's documented model schema: per tree left_children, right_children,
// split_indices, split_conditions; a leaf has left child -1 and its output in split_conditions).
// Numerical splits only. Throws forestpilot::Error on a model that is not of that schema.
std::vector<RegressionTree> trees_from_xgboost_json(std::string_view model);

}  // namespace forestpilot
