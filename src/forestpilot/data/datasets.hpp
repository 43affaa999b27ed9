// Training sets: recordings (SQLite) and CSV files streamed into the ridge trainer.
//
// Neither loads the data into memory: samples go one by one into RidgeTrainer's sufficient
// statistics (learning/trainer.hpp), so the number of frames is bounded by time, not memory.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "forestpilot/core/progress.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/learning/learner.hpp"
#include "forestpilot/learning/trainer.hpp"

namespace forestpilot {

// ProgressFn: core/progress.hpp

// Recordings as a learner's Dataset (learning/learner.hpp): the labelled frames passing `filter`
// (labels of filter.label_source) of every file, flights listed file by file in flight order,
// which fixes the held-out split. Errors (forestpilot::Error): a missing or foreign file, layouts
// or cameras that differ between files (naming both), a NaN feature (naming file, flight, frame).
class RecordingDataset : public Dataset {
 public:
  RecordingDataset(std::vector<std::string> paths, SampleFilter filter);
  ~RecordingDataset() override;
  const FeatureLayout& layout() const override;
  std::optional<CameraSpec> camera() const override { return camera_; }
  std::vector<FlightInfo> flights() const override { return flights_; }
  std::vector<std::string> sources() const override { return paths_; }
  std::vector<int> iterations() const override;
  void for_each(const Visit& visit) const override;
  void for_each_in(int first, int last, const Visit& visit) const override;
  // Errors (forestpilot::Error) naming the file, segment and frame: a frame recorded without its
  // image (--frames none) or a corrupt one.
  void for_each_frame(const FrameVisit& visit, bool previous) const override;
  std::int64_t samples() const { return samples_; }

 private:
  std::vector<std::string> paths_;
  SampleFilter filter_;
  std::vector<std::unique_ptr<RecordingReader>> readers_;
  std::vector<FlightInfo> flights_;
  std::vector<std::unordered_map<std::int64_t, int>> index_;  // per file: flight id -> flight
  std::optional<CameraSpec> camera_;
  std::int64_t samples_ = 0;
};

// Trains on the labelled frames (passing `filter`) of every recording in `paths`. All recordings
// must hold the same feature layout; flights are listed file by file in flight order, which fixes
// the held-out split. Errors (forestpilot::Error): a missing or foreign file, layouts that differ
// between files (naming both), a NaN feature (naming file, flight and frame), no labelled frame.
TrainingResult train_on_recordings(const std::vector<std::string>& paths,
                                   const SampleFilter& filter, const TrainerOptions& options,
                                   const ProgressFn& progress = {});
// The same over the ranks of `team` (each adds its share of the flights): the model on rank 0,
// nullopt on the others.
std::optional<TrainingResult> train_on_recordings(const std::vector<std::string>& paths,
                                                  const SampleFilter& filter,
                                                  const TrainerOptions& options,
                                                  const ProgressFn& progress, const Team& team);

// How well a policy imitates the expert on recorded frames (labelled frames passing the filter).
struct PolicyEvaluation {
  std::int64_t samples = 0;
  int flights = 0;
  double mse = 0.0;            // mean (clamp(w'^T x + b') - label)^2: the imitation loss
  double mse_unclipped = 0.0;  // linear policies: mean (w'^T x + b' - label)^2, what lambda
                               // selection minimizes; NaN for other formats
};

// Evaluates `policy` on every labelled frame (passing `filter`) of `paths`, streaming. Errors as
// train_on_recordings(), and a recording of another layout than the policy's. With no frame,
// samples = 0 and both errors are NaN.
PolicyEvaluation evaluate_policy(const Policy& policy, const std::vector<std::string>& paths,
                                 const SampleFilter& filter = {});

// A CSV of feature vectors and labels: a header row names each feature column as
// FeatureLayout::feature_name() does ("radon[0]", ...) in layout order, the last column is
// "label", and an optional column "flight" (anywhere before "label") groups rows into flights for
// the held-out split; without it the file is one flight.
class CsvDataset {
 public:
  // Reads the header. Throws forestpilot::Error on a missing file or a malformed header.
  explicit CsvDataset(std::string path);

  const std::vector<std::string>& feature_columns() const { return features_; }
  bool has_flight_column() const { return flight_column_ >= 0; }

  // The paper's layout over an nx x ny grid with the groups the header names.
  FeatureLayout paper_layout(int nx, int ny) const;

  // Trains on every row; the header must match `layout` column for column (Error naming the first
  // column that differs). Reads the file twice (flights first, for the held-out split).
  TrainingResult train(const FeatureLayout& layout, const TrainerOptions& options,
                       const ProgressFn& progress = {}) const;

 private:
  std::string path_;
  std::vector<std::string> features_;
  int flight_column_ = -1;
  int label_column_ = -1;
  int columns_ = 0;
};

}  // namespace forestpilot
