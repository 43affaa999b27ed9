#include "forestpilot/learning/boosted_learner.hpp"

#include <xgboost/c_api.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <string_view>
#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

// XGBoost's C API returns non-zero on failure, with the reason in XGBGetLastError().
void check(int rc, const char* what) {
  if (rc != 0)
    throw Error(std::string("boosted learner: XGBoost ") + what + ": " + XGBGetLastError());
}

struct MatrixFree {
  void operator()(void* h) const { XGDMatrixFree(h); }
};
struct BoosterFree {
  void operator()(void* h) const { XGBoosterFree(h); }
};
using Matrix = std::unique_ptr<void, MatrixFree>;
using Booster = std::unique_ptr<void, BoosterFree>;

// The samples of a dataset, row-major, in the dataset's order, and which rows are held out.
struct Samples {
  int dim = 0;
  std::vector<float> x;
  std::vector<float> y;
  std::vector<int> train_rows, heldout_rows;
  std::int64_t rows() const { return static_cast<std::int64_t>(y.size()); }
  std::span<const float> row(std::int64_t i) const {
    return {x.data() + i * dim, static_cast<std::size_t>(dim)};
  }
};

Matrix make_matrix(const Samples& s) {
  DMatrixHandle h = nullptr;
  check(XGDMatrixCreateFromMat(s.x.data(), static_cast<bst_ulong>(s.rows()),
                               static_cast<bst_ulong>(s.dim),
                               std::numeric_limits<float>::quiet_NaN(), &h),
        "making the training matrix");
  Matrix m(h);
  check(XGDMatrixSetFloatInfo(h, "label", s.y.data(), static_cast<bst_ulong>(s.y.size())),
        "setting the labels");
  return m;
}

Matrix slice(const Matrix& all, const std::vector<int>& rows) {
  DMatrixHandle h = nullptr;
  check(XGDMatrixSliceDMatrix(all.get(), rows.data(), static_cast<bst_ulong>(rows.size()), &h),
        "selecting the training rows");
  return Matrix(h);
}

double mean_label(const Samples& s, const std::vector<int>* rows) {
  double sum = 0.0;
  const std::int64_t n = rows ? static_cast<std::int64_t>(rows->size()) : s.rows();
  for (std::int64_t i = 0; i < n; ++i) sum += s.y[rows ? (*rows)[i] : i];
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

std::string shortest(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::vector<RegressionTree> read_trees(const Booster& booster) {
  bst_ulong len = 0;
  const char* buf = nullptr;
  check(XGBoosterSaveModelToBuffer(booster.get(), R"({"format": "json"})", &len, &buf),
        "saving the model");
  return trees_from_xgboost_json(std::string_view(buf, len));
}

// Asked every 10 trees with the trees so far: whether to stop growing.
using StopFn = std::function<bool(const std::vector<RegressionTree>&)>;

// Grows up to `rounds` trees on `train` from `base`, fewer when `stop` says so.
std::vector<RegressionTree> grow(const Matrix& train, double base, int rounds,
                                 const BoostedOptions& o, const ProgressFn& progress,
                                 const std::string& stage, const StopFn& stop = {}) {
  BoosterHandle h = nullptr;
  DMatrixHandle mats[] = {train.get()};
  check(XGBoosterCreate(mats, 1, &h), "creating the booster");
  Booster booster(h);
  const std::pair<const char*, std::string> params[] = {
      {"booster", "gbtree"},
      {"objective", "reg:squarederror"},
      {"tree_method", "hist"},
      {"max_depth", std::to_string(o.depth)},
      {"eta", shortest(o.eta)},
      {"subsample", shortest(o.subsample)},
      {"colsample_bytree", shortest(o.colsample)},
      {"min_child_weight", shortest(o.min_child_weight)},
      {"lambda", shortest(o.l2)},
      {"max_bin", std::to_string(o.max_bin)},
      {"base_score", shortest(base)},
      {"seed", std::to_string(o.seed)},
      {"nthread", std::to_string(o.threads)},
      {"verbosity", "0"},
  };
  for (const auto& [key, value] : params)
    check(XGBoosterSetParam(h, key, value.c_str()), (std::string("setting ") + key).c_str());
  for (int r = 0; r < rounds; ++r) {
    check(XGBoosterUpdateOneIter(h, r, train.get()), "growing a tree");
    if (progress && ((r + 1) % 50 == 0 || r + 1 == rounds))
      progress(stage + ": " + std::to_string(r + 1) + " of " + std::to_string(rounds) + " trees");
    if (stop && (r + 1) % 10 == 0 && r + 1 < rounds && stop(read_trees(booster))) {
      if (progress) progress(stage + ": stopped at " + std::to_string(r + 1) + " trees");
      break;
    }
  }
  return read_trees(booster);
}

// The mean squared error on `rows` of every prefix of a growing ensemble: errors()[k] with the
// first k trees. Each tree is walked once per row.
class PrefixErrors {
 public:
  PrefixErrors(const Samples& s, const std::vector<int>& rows, double base)
      : s_(s), rows_(rows), u_(rows.size(), base) {
    add_error();
  }
  void extend(const std::vector<RegressionTree>& trees) {
    for (std::size_t t = errors_.size() - 1; t < trees.size(); ++t) {
      for (std::size_t i = 0; i < rows_.size(); ++i) u_[i] += trees[t].leaf(s_.row(rows_[i]));
      add_error();
    }
  }
  const std::vector<double>& errors() const { return errors_; }
  // The smallest prefix within 0.1% of the least error (at least one tree).
  int chosen() const {
    const double best = *std::min_element(errors_.begin(), errors_.end());
    int k = 0;
    while (errors_[k] > best * (1.0 + 1e-3)) ++k;
    return std::max(k, std::min<int>(1, static_cast<int>(errors_.size()) - 1));
  }

 private:
  void add_error() {
    double sum = 0.0;
    for (std::size_t i = 0; i < rows_.size(); ++i) {
      const double e = u_[i] - s_.y[rows_[i]];
      sum += e * e;
    }
    errors_.push_back(sum / static_cast<double>(std::max<std::size_t>(rows_.size(), 1)));
  }
  const Samples& s_;
  const std::vector<int>& rows_;
  std::vector<double> u_;  // per row: base + the trees so far
  std::vector<double> errors_;
};

double mse(const TreeEnsemble& m, const Samples& s) {
  double sum = 0.0;
  for (std::int64_t i = 0; i < s.rows(); ++i) {
    const double e = m.predict_raw(s.row(i)) - s.y[i];
    sum += e * e;
  }
  return s.rows() > 0 ? sum / static_cast<double>(s.rows()) : 0.0;
}

Samples read_samples(const Dataset& data, const HeldoutSplit& split, std::int64_t total,
                     const ProgressFn& progress) {
  Samples s;
  s.dim = data.layout().dim();
  s.x.reserve(static_cast<std::size_t>(total) * s.dim);
  s.y.reserve(static_cast<std::size_t>(total));
  std::vector<std::int64_t> seen(data.flights().size(), 0);
  data.for_each([&](int flight, std::span<const float> features, double label) {
    if (static_cast<int>(features.size()) != s.dim)
      throw Error("boosted learner: a sample of flight " + std::to_string(flight) + " has " +
                  std::to_string(features.size()) + " features, the layout " +
                  std::to_string(s.dim));
    if (!std::isfinite(label))
      throw Error("boosted learner: a label of flight " + std::to_string(flight) +
                  " is not finite; relabel the recording");
    for (const float v : features)
      if (!std::isfinite(v))
        throw Error("boosted learner: a feature vector of flight " + std::to_string(flight) +
                    " holds a non-finite number; record the flight again");
    const int row = static_cast<int>(s.y.size());
    (split.heldout(flight, seen[flight]++) ? s.heldout_rows : s.train_rows).push_back(row);
    s.x.insert(s.x.end(), features.begin(), features.end());
    s.y.push_back(static_cast<float>(label));
    if (progress && s.y.size() % 20000 == 0)
      progress("read " + std::to_string(s.y.size()) + " frames");
  });
  return s;
}

}  // namespace

std::vector<RegressionTree> trees_from_xgboost_json(std::string_view model) {
  try {
    const nlohmann::json j = nlohmann::json::parse(model);
    std::vector<RegressionTree> trees;
    for (const auto& t : j.at("learner").at("gradient_booster").at("model").at("trees")) {
      const auto left = t.at("left_children").get<std::vector<std::int32_t>>();
      const auto right = t.at("right_children").get<std::vector<std::int32_t>>();
      const auto feature = t.at("split_indices").get<std::vector<std::int32_t>>();
      const auto cond = t.at("split_conditions").get<std::vector<double>>();
      const std::size_t n = left.size();
      if (n == 0 || right.size() != n || feature.size() != n || cond.size() != n)
        throw Error("XGBoost model: tree " + std::to_string(trees.size()) +
                    " has arrays of different lengths or none");
      if (t.contains("split_type"))
        for (const auto& type : t.at("split_type"))
          if (type.get<int>() != 0)
            throw Error("XGBoost model: a categorical split; only numerical splits are read");
      // renumbered breadth first from the root: children after their parent, and nodes a
      // pruning left unreachable dropped
      RegressionTree tree;
      std::vector<std::int32_t> order{0};
      for (std::size_t k = 0; k < order.size(); ++k) {
        const std::int32_t i = order[k];
        if (i < 0 || static_cast<std::size_t>(i) >= n || order.size() > n)
          throw Error("XGBoost model: tree " + std::to_string(trees.size()) +
                      " has a child outside the tree or a cycle");
        const bool leaf = left[i] < 0;
        tree.feature.push_back(leaf ? -1 : feature[i]);
        tree.threshold.push_back(leaf ? 0.0f : static_cast<float>(cond[i]));
        tree.value.push_back(leaf ? static_cast<float>(cond[i]) : 0.0f);
        tree.left.push_back(leaf ? -1 : static_cast<std::int32_t>(order.size()));
        tree.right.push_back(leaf ? -1 : static_cast<std::int32_t>(order.size() + 1));
        if (!leaf) {
          order.push_back(left[i]);
          order.push_back(right[i]);
        }
      }
      trees.push_back(std::move(tree));
    }
    return trees;
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("XGBoost model: not of XGBoost's JSON model schema (") + e.what() +
                ")");
  }
}

BoostedOptions BoostedOptions::from_json(const nlohmann::json& j) {
  BoostedOptions o;
  const char* known =
      "rounds, depth, eta, subsample, colsample, min_child_weight, l2, max_bin, seed, patience, "
      "threads, heldout_fraction";
  read_learner_options("boosted", j, known, [&](const LearnerOption& v) {
    const std::string& key = v.key();
    if (key == "rounds")
      o.rounds = v.integer(1, 100000);
    else if (key == "depth")
      o.depth = v.integer(1, 16);
    else if (key == "eta")
      o.eta = v.number(1e-6, 1.0);
    else if (key == "subsample")
      o.subsample = v.number(1e-3, 1.0);
    else if (key == "colsample")
      o.colsample = v.number(1e-3, 1.0);
    else if (key == "min_child_weight")
      o.min_child_weight = v.number(0.0, 1e9);
    else if (key == "l2")
      o.l2 = v.number(0.0, 1e9);
    else if (key == "max_bin")
      o.max_bin = v.integer(2, 65536);
    else if (key == "seed")
      o.seed = static_cast<std::uint64_t>(v.integer(0, 1 << 30));
    else if (key == "patience")
      o.patience = v.integer(0, 100000);
    else if (key == "threads")
      o.threads = v.integer(1, 256);
    else if (key == "heldout_fraction")
      o.heldout_fraction = v.number(0.01, 0.5);
    else
      return false;
    return true;
  });
  return o;
}

nlohmann::json BoostedOptions::to_json() const {
  return {{"rounds", rounds},
          {"depth", depth},
          {"eta", eta},
          {"subsample", subsample},
          {"colsample", colsample},
          {"min_child_weight", min_child_weight},
          {"l2", l2},
          {"max_bin", max_bin},
          {"seed", seed},
          {"patience", patience},
          {"heldout_fraction", heldout_fraction}};
}

BoostedLearner::BoostedLearner(BoostedOptions options) : options_(std::move(options)) {}

nlohmann::json BoostedLearner::fingerprint() const {
  nlohmann::json j = options_.to_json();
  j["learner"] = name();
  return j;
}

BoostedFit BoostedLearner::fit_model(const Dataset& data, const ProgressFn& progress) const {
  const BoostedOptions& o = options_;
  const std::vector<FlightInfo> flights = data.flights();
  std::int64_t total = 0;
  for (const auto& f : flights) total += f.frames;
  if (progress)
    progress(std::to_string(total) + " labelled frames in " + std::to_string(flights.size()) +
             " flight(s)");
  if (total == 0) throw Error("the data hold no labelled frame; label the frames first");
  const HeldoutSplit split(flights, o.heldout_fraction, o.single_flight_blocks);
  const Samples s = read_samples(data, split, total, progress);
  if (s.rows() == 0) throw Error("the data hold no labelled frame; label the frames first");
  const Matrix all = make_matrix(s);

  TreeEnsemble m(data.layout());
  m.camera = data.camera();
  m.learner_options = o.to_json();
  int rounds = o.rounds, grown = 0;
  double heldout_mse = std::numeric_limits<double>::quiet_NaN();
  nlohmann::json curve = nlohmann::json::array();  // held-out MSE every 10 trees
  std::string rounds_rule = "all " + std::to_string(o.rounds) + " (no held-out data)";
  if (!s.train_rows.empty() && !s.heldout_rows.empty()) {
    // trees on the training flights until the held-out error has not improved for `patience`
    const double trial_base = mean_label(s, &s.train_rows);
    PrefixErrors heldout(s, s.heldout_rows, trial_base);
    const StopFn stop = [&](const std::vector<RegressionTree>& trees) {
      heldout.extend(trees);
      return o.patience > 0 && static_cast<int>(trees.size()) - heldout.chosen() >= o.patience;
    };
    heldout.extend(grow(slice(all, s.train_rows), trial_base, o.rounds, o, progress,
                        "training flights", stop));
    const std::vector<double>& e = heldout.errors();
    rounds = heldout.chosen();
    grown = static_cast<int>(e.size()) - 1;
    heldout_mse = e[rounds];
    for (std::size_t k = 0; k < e.size(); k += 10) curve.push_back({k, e[k]});
    rounds_rule = "held-out error: " + std::to_string(rounds) + " of " +
                  std::to_string(e.size() - 1) + " grown (at most " + std::to_string(o.rounds) +
                  ")";
    if (progress)
      progress("held-out MSE " + shortest(e[0]) + " with no tree, " + shortest(heldout_mse) +
               " with " + std::to_string(rounds) + " trees; refitting on all " +
               std::to_string(s.rows()) + " samples");
  }
  m.base = mean_label(s, nullptr);
  m.trees = grow(all, m.base, rounds, o, progress, "all flights");

  TrainingProvenance& t = m.training;
  t.sources = data.sources();
  t.iterations = data.iterations();
  t.samples = s.rows();
  t.heldout_samples = static_cast<std::int64_t>(s.heldout_rows.size());
  t.flights = static_cast<int>(flights.size());
  t.heldout_flights = split.heldout_units();
  t.split_rule = split.rule();
  t.lambda_rule = "trees: " + rounds_rule;
  t.heldout_mse = heldout_mse;
  t.train_mse = mse(m, s);

  FitSummary f;
  f.learner = name();
  f.samples = s.rows();
  f.heldout_mse = heldout_mse;
  f.train_mse = t.train_mse;
  f.details = {
      {"trees", rounds},        {"grown_on_training_flights", grown}, {"rounds_rule", rounds_rule},
      {"heldout_curve", curve}, {"split_rule", split.rule()},         {"options", o.to_json()}};
  f.brief = "boosted trees: " + std::to_string(rounds) + " trees of depth " +
            std::to_string(o.depth) + " (" + rounds_rule + ") on " + std::to_string(s.rows()) +
            " samples; held-out MSE " + shortest(heldout_mse) + ", training MSE " +
            shortest(t.train_mse);
  return {std::move(m), std::move(f)};
}

FitSummary BoostedLearner::fit(const Dataset& data, const std::string& policy_path,
                               const ProgressFn& progress, const Team& team) const {
  std::optional<FitSummary> leader_summary;
  if (team.leader()) {
    BoostedFit r = fit_model(data, progress);
    r.model.save(policy_path);
    r.summary.policy_path = policy_path;
    leader_summary = std::move(r.summary);
  }
  return broadcast_fit_summary(team, leader_summary ? &*leader_summary : nullptr);
}

}  // namespace forestpilot
