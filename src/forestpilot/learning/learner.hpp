// The train stage of DAgger as a plug-in: a Learner turns a labelled Dataset into a policy file.
//
//     RidgeLearner ridge;                                   // the paper's grouped ridge regression
//     FitSummary s = ridge.fit(dataset, "policy-3.json", progress);
//     std::shared_ptr<const Policy> p = load_policy(s.policy_path);
//
// A Dataset streams labelled samples flight by flight in a fixed order (recordings implement it
// in data/); a learner may read it more than once. A learner writes a file of a format that
// load_policy() knows (policy.hpp: a new learner registers its format there), with the layout and
// the camera of the data. Learners are made by name for the command line (make_learner); adding
// one touches neither dagger/ nor eval/.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/progress.hpp"
#include "forestpilot/core/team.hpp"
#include "forestpilot/learning/trainer.hpp"
#include "forestpilot/vision/layout.hpp"

namespace forestpilot {

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual const FeatureLayout& layout() const = 0;
  // The camera all samples were taken with; empty when unknown (old recordings, CSV files).
  virtual std::optional<CameraSpec> camera() const = 0;
  // The flights in their fixed order, with how many labelled samples each will give.
  virtual std::vector<FlightInfo> flights() const = 0;
  virtual std::vector<std::string> sources() const = 0;  // files, for provenance
  virtual std::vector<int> iterations() const = 0;       // DAgger iterations of the samples
  // Streams every labelled sample: index into flights(), its feature vector, its label.
  using Visit = std::function<void(int flight, std::span<const float> features, double label)>;
  virtual void for_each(const Visit& visit) const = 0;
  // The samples of flights [first, last) only (on several ranks the trainer asks for its flights
  // one at a time, learning/flight_chain.hpp). By default for_each() with the others skipped, a
  // whole pass per call; a source that can seek overrides it.
  virtual void for_each_in(int first, int last, const Visit& visit) const;
  // Streams every labelled sample as for_each() does, with its camera frame decoded to 8-bit BGR
  // at the camera's size: what a learner on pixels reads. With `previous`, also the frame of the
  // control step before it in the same flight segment (empty at a segment's first step, or when
  // that frame was not stored; empty too without `previous`). By default an Error that says the
  // source keeps no frames; recordings with stored frames override it.
  using FrameVisit = std::function<void(int flight, std::span<const float> features, double label,
                                        const cv::Mat& frame, const cv::Mat& previous)>;
  virtual void for_each_frame(const FrameVisit& visit, bool previous) const;
};

struct FitSummary {
  std::string learner;      // e.g. "ridge"
  std::string policy_path;  // the file written
  std::int64_t samples = 0;
  double heldout_mse = std::numeric_limits<double>::quiet_NaN();  // NaN: no held-out data
  double train_mse = std::numeric_limits<double>::quiet_NaN();
  nlohmann::json details = nlohmann::json::object();  // the learner's own (ridge: lambda, trials)
  std::string brief;                                  // a paragraph for the terminal
};

class Learner {
 public:
  virtual ~Learner() = default;
  virtual std::string name() const = 0;
  // The learner and its options: what must not change when a DAgger run is resumed.
  virtual nlohmann::json fingerprint() const = 0;
  // The extension of the files it writes (DAgger names them policy-N and this).
  virtual std::string policy_extension() const { return ".json"; }
  // True when it trains on the stored camera frames (Dataset::for_each_frame), not only on the
  // feature vectors: DAgger then requires recordings that keep them.
  virtual bool reads_frames() const { return false; }
  // Fits a policy to `data` and writes it to `policy_path`. Throws forestpilot::Error when `data`
  // has no labelled sample, or on what the data source reports. On a team of several ranks
  // (an MPI job) every rank calls fit() with the same data and may do part of the work; rank 0
  // writes the file and every rank returns its summary. A learner that does not share its work
  // fits on rank 0 alone and broadcasts the summary (Team::broadcast).
  virtual FitSummary fit(const Dataset& data, const std::string& policy_path,
                         const ProgressFn& progress, const Team& team) const = 0;
  FitSummary fit(const Dataset& data, const std::string& policy_path,
                 const ProgressFn& progress = {}) const {
    return fit(data, policy_path, progress, solo_team());
  }
};

// A FitSummary as JSON (a DAgger run's state, a summary sent between ranks) and back.
nlohmann::json to_json(const FitSummary& summary);
FitSummary fit_summary_from_json(const nlohmann::json& j);
// The leader's summary of a fit on every rank of `team`: the leader passes its summary, the
// others null. One process returns it as it is.
FitSummary broadcast_fit_summary(const Team& team, const FitSummary* leader_summary);

// The paper's learner: grouped ridge regression (trainer.hpp), lambda chosen on held-out flights
// unless fixed; writes a linear model file (linear_model.hpp).
class RidgeLearner : public Learner {
 public:
  explicit RidgeLearner(TrainerOptions options = {});
  std::string name() const override { return "ridge"; }
  nlohmann::json fingerprint() const override;
  using Learner::fit;
  FitSummary fit(const Dataset& data, const std::string& policy_path, const ProgressFn& progress,
                 const Team& team) const override;
  // The model itself, not written (train, the feature ablation): on rank 0 of `team`; nullopt on
  // the other ranks, which add their share of the statistics.
  std::optional<TrainingResult> fit_model(const Dataset& data, const ProgressFn& progress,
                                          const Team& team) const;
  TrainingResult fit_model(const Dataset& data, const ProgressFn& progress = {}) const {
    return *fit_model(data, progress, solo_team());
  }
  const TrainerOptions& options() const { return options_; }

 private:
  TrainerOptions options_;
};

// One entry of a learner's options (--learner-options), read with its type and range checked:
// each error names the learner, the option, what it takes and what it got.
class LearnerOption {
 public:
  LearnerOption(std::string_view learner, const std::string& key, const nlohmann::json& value)
      : learner_(learner), key_(key), value_(value) {}
  const std::string& key() const { return key_; }
  const nlohmann::json& value() const { return value_; }
  double number(double lo, double hi) const;  // in [lo, hi]
  int integer(int lo, int hi) const;          // a whole number in [lo, hi]
  int integer_or_zero(int lo, int hi) const;  // 0 (off) or a whole number in [lo, hi]
  bool boolean() const;
  // true (all of `allowed`), false (none) or a list of distinct names out of `allowed`; returned
  // in `allowed`'s order
  std::vector<std::string> subset(const std::vector<std::string>& allowed) const;

 private:
  [[noreturn]] void reject(std::string_view must) const;  // "learner L: option K must ..."
  std::string_view learner_;
  const std::string& key_;
  const nlohmann::json& value_;
};

// Reads a learner's options object: `read` takes each entry and returns false for a key it does
// not know, which is then an Error listing `known` (e.g. "rounds, depth, eta"). Options that are
// not a JSON object are an Error too.
void read_learner_options(std::string_view learner, const nlohmann::json& options,
                          std::string_view known,
                          const std::function<bool(const LearnerOption&)>& read);

// Learners by name with their options as JSON, for the command line: "ridge" ({"lambda":
// number}, optional) from the start; a new learner registers its maker (thread-safe). The maker
// throws forestpilot::Error on options it does not take; make_learner throws one naming the
// choices for an unknown name.
using LearnerMaker = std::function<std::unique_ptr<Learner>(const nlohmann::json& options)>;
void register_learner(const std::string& name, LearnerMaker maker);
std::unique_ptr<Learner> make_learner(const std::string& name,
                                      const nlohmann::json& options = nlohmann::json::object());
std::vector<std::string> learner_names();  // sorted

}  // namespace forestpilot
