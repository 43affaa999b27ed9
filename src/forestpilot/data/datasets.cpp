#include "forestpilot/data/datasets.hpp"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <unordered_map>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

constexpr std::int64_t kProgressEvery = 20000;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '"')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '"' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Splits one CSV line (no quoting of commas) into `out`.
void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(
        trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

// The stored camera frame of `sample`, decoded to 8-bit BGR.
cv::Mat stored_frame(const RecordingReader& reader, const Sample& sample) {
  cv::Mat frame = reader.frame_image(sample.segment_id, sample.frame_index);
  if (frame.empty())
    throw Error(reader.path() + ": segment " + std::to_string(sample.segment_id) + ", frame " +
                std::to_string(sample.frame_index) +
                " has no stored camera frame, which a policy on pixels needs; record with "
                "--frames jpeg (dagger's default) or png");
  return frame;
}

// The stored frame of the control step before `sample` in its segment; empty at the segment's
// first step or when that frame has no stored image.
cv::Mat previous_frame(const RecordingReader& reader, const Sample& sample) {
  const auto before = reader.previous_frame_index(sample.segment_id, sample.frame_index);
  return before ? reader.frame_image(sample.segment_id, *before) : cv::Mat();
}

}  // namespace

RecordingDataset::RecordingDataset(std::vector<std::string> paths, SampleFilter filter)
    : paths_(std::move(paths)), filter_(std::move(filter)) {
  if (paths_.empty()) throw Error("no recording given; pass --data FILE.db");
  // a recording of an MPI job is several shard files: the readers are per file, in rank order
  std::vector<std::string> files;
  for (const auto& given : paths_)
    for (const auto& f : recording_files(given)) files.push_back(f);
  for (const auto& p : files) {
    readers_.push_back(std::make_unique<RecordingReader>(p));
    const RecordingReader& r = *readers_.back();
    if (!(r.layout() == readers_.front()->layout()))
      throw Error(p + ": its features have the layout '" + r.layout().describe() + "' but " +
                  files.front() + " has '" + readers_.front()->layout().describe() +
                  "'; train on recordings of one layout only");
    const auto camera = r.run().camera;
    if (readers_.size() == 1) {
      camera_ = camera;
    } else if (camera_.has_value() != camera.has_value() ||
               (camera && !same_camera(*camera, *camera_))) {
      auto name = [](const std::optional<CameraSpec>& c) {
        return c ? c->str() : std::string("an unknown camera");
      };
      throw Error(p + ": recorded with " + name(camera) + " but " + files.front() + " with " +
                  name(camera_) + "; train on recordings of one camera only");
    }
  }
  // the flights, file by file: this order fixes the held-out split
  index_.resize(readers_.size());
  for (std::size_t r = 0; r < readers_.size(); ++r)
    for (const FlightRecord& f : readers_[r]->flights(filter_)) {
      index_[r][f.flight_id] = static_cast<int>(flights_.size());
      flights_.push_back({files[r] + "#" + std::to_string(f.flight_id), f.samples});
      samples_ += f.samples;
    }
}

RecordingDataset::~RecordingDataset() = default;

const FeatureLayout& RecordingDataset::layout() const {
  return readers_.front()->layout();
}

std::vector<int> RecordingDataset::iterations() const {
  std::set<int> all;
  for (const auto& r : readers_)
    for (int it : r->iterations())
      if (filter_.iterations.empty() ||
          std::find(filter_.iterations.begin(), filter_.iterations.end(), it) !=
              filter_.iterations.end())
        all.insert(it);
  return {all.begin(), all.end()};
}

void RecordingDataset::for_each(const Visit& visit) const {
  for (std::size_t r = 0; r < readers_.size(); ++r)
    readers_[r]->for_each_sample(
        filter_, [&](const Sample& s) { visit(index_[r].at(s.flight_id), s.features, s.label); });
}

void RecordingDataset::for_each_frame(const FrameVisit& visit, bool previous) const {
  const cv::Mat none;
  for (std::size_t r = 0; r < readers_.size(); ++r)
    readers_[r]->for_each_sample(filter_, [&](const Sample& s) {
      visit(index_[r].at(s.flight_id), s.features, s.label, stored_frame(*readers_[r], s),
            previous ? previous_frame(*readers_[r], s) : none);
    });
}

void RecordingDataset::for_each_in(int first, int last, const Visit& visit) const {
  // each file's flights of the range, read by flight id
  for (std::size_t r = 0; r < readers_.size(); ++r) {
    SampleFilter filter = filter_;
    for (const auto& [flight_id, index] : index_[r])
      if (index >= first && index < last) filter.flights.push_back(flight_id);
    if (filter.flights.empty()) continue;
    std::sort(filter.flights.begin(), filter.flights.end());
    readers_[r]->for_each_sample(
        filter, [&](const Sample& s) { visit(index_[r].at(s.flight_id), s.features, s.label); });
  }
}

std::optional<TrainingResult> train_on_recordings(const std::vector<std::string>& paths,
                                                  const SampleFilter& filter,
                                                  const TrainerOptions& options,
                                                  const ProgressFn& progress, const Team& team) {
  const RecordingDataset data(paths, filter);
  if (data.samples() == 0)
    throw Error("the recordings hold no frame labelled by '" + filter.label_source + "'" +
                std::string(filter.iterations.empty() ? "" : " in the selected iterations") +
                "; record labelled flights first");
  return RidgeLearner(options).fit_model(data, progress, team);
}

TrainingResult train_on_recordings(const std::vector<std::string>& paths,
                                   const SampleFilter& filter, const TrainerOptions& options,
                                   const ProgressFn& progress) {
  return *train_on_recordings(paths, filter, options, progress, solo_team());
}

PolicyEvaluation evaluate_policy(const Policy& policy, const std::vector<std::string>& paths,
                                 const SampleFilter& filter) {
  SampleFilter labelled = filter;
  labelled.require_label = true;
  const auto* linear = dynamic_cast<const LinearPolicy*>(&policy);  // the unclipped error
  const FeatureLayout& layout = policy.info().layout;
  PolicyEvaluation out;
  double sse = 0.0, sse_unclipped = 0.0;
  for (const auto& p : paths) {
    const RecordingReader reader(p);
    if (!(reader.layout() == layout))
      throw Error(p + ": its features have the layout '" + reader.layout().describe() +
                  "' but the policy was trained for '" + layout.describe() +
                  "'; evaluate on recordings of the policy's layout");
    out.flights += static_cast<int>(reader.flights(labelled).size());
    out.samples += reader.for_each_sample(labelled, [&](const Sample& s) {
      PolicyInput input{.features = s.features};
      if (policy.sees_frame()) input.frame = stored_frame(reader, s);
      if (policy.sees_previous_frame()) input.previous_frame = previous_frame(reader, s);
      const double clipped = policy.predict(input);
      sse += (clipped - s.label) * (clipped - s.label);
      if (linear) {
        const double raw = linear->predict_raw(s.features);
        sse_unclipped += (raw - s.label) * (raw - s.label);
      }
    });
  }
  const double n = static_cast<double>(out.samples);
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  out.mse = out.samples ? sse / n : nan;
  out.mse_unclipped = out.samples && linear ? sse_unclipped / n : nan;
  return out;
}

CsvDataset::CsvDataset(std::string path) : path_(std::move(path)) {
  std::ifstream in(path_);
  if (!in) throw Error(path_ + ": cannot open the CSV file; check the path");
  std::string line;
  if (!std::getline(in, line))
    throw Error(path_ + ": the CSV file is empty; expected a header row of feature names");
  std::vector<std::string_view> cols;
  split(line, cols);
  columns_ = static_cast<int>(cols.size());
  if (cols.back() != "label")
    throw Error(path_ + ": the last column of the header is '" + std::string(cols.back()) +
                "', expected 'label'");
  label_column_ = columns_ - 1;
  for (int c = 0; c < label_column_; ++c) {
    if (cols[c] == "flight") {
      flight_column_ = c;
      continue;
    }
    if (cols[c].find('[') == std::string_view::npos || cols[c].back() != ']')
      throw Error(path_ + ": header column " + std::to_string(c + 1) + " is '" +
                  std::string(cols[c]) + "', expected a feature name like 'radon[0]'");
    features_.emplace_back(cols[c]);
  }
  if (features_.empty()) throw Error(path_ + ": the header names no feature column");
}

FeatureLayout CsvDataset::paper_layout(int nx, int ny) const {
  std::set<std::string> names;
  for (const auto& f : features_) names.insert(f.substr(0, f.find('[')));
  GroupSelection g;
  g.radon = names.count(std::string(kRadon)) > 0;
  g.structure_tensor = names.count(std::string(kStructureTensor)) > 0;
  g.laws = names.count(std::string(kLaws)) > 0;
  g.flow = names.count(std::string(kFlow)) > 0;
  g.command_history = names.count(std::string(kCommandHistory)) > 0;
  g.drift = names.count(std::string(kDrift)) > 0;
  g.yaw_deviation = names.count(std::string(kYawDeviation)) > 0;
  return FeatureLayout::paper(nx, ny, g);
}

TrainingResult CsvDataset::train(const FeatureLayout& layout, const TrainerOptions& options,
                                 const ProgressFn& progress) const {
  if (static_cast<int>(features_.size()) != layout.dim())
    throw Error(path_ + ": the header names " + std::to_string(features_.size()) +
                " feature columns but the layout '" + layout.describe() + "' has " +
                std::to_string(layout.dim()) + "; pass the grid the features were made with");
  for (int i = 0; i < layout.dim(); ++i)
    if (features_[i] != layout.feature_name(i))
      throw Error(path_ + ": feature column " + std::to_string(i + 1) + " is '" + features_[i] +
                  "' but the layout '" + layout.describe() + "' expects '" +
                  layout.feature_name(i) + "' there; write the columns in layout order");

  // pass 1: the flights in order of first appearance and their row counts
  std::vector<FlightInfo> flights;
  std::map<std::string, int> flight_index;
  bool contiguous = true;  // each flight's rows together
  int last_flight = -1;
  std::string line;
  std::vector<std::string_view> cols;
  {
    std::ifstream in(path_);
    std::getline(in, line);
    std::int64_t row = 0;
    while (std::getline(in, line)) {
      ++row;
      if (trim(line).empty()) continue;
      std::string key = "all";
      if (flight_column_ >= 0) {
        split(line, cols);
        if (static_cast<int>(cols.size()) != columns_)
          throw Error(path_ + ": row " + std::to_string(row) + " has " +
                      std::to_string(cols.size()) + " columns, the header " +
                      std::to_string(columns_));
        key = std::string(cols[flight_column_]);
      }
      auto [it, fresh] = flight_index.emplace(key, static_cast<int>(flights.size()));
      if (fresh) flights.push_back({path_ + "#" + key, 0});
      contiguous = contiguous && (fresh || it->second == last_flight);
      last_flight = it->second;
      ++flights[it->second].frames;
    }
  }
  if (flights.empty()) throw Error(path_ + ": the CSV file has a header but no data row");
  if (progress) progress(path_ + ": " + std::to_string(flights.size()) + " flight(s)");

  // pass 2: parse and train; the trainer takes each flight's rows together, so a file whose
  // flights interleave is read once per flight
  RidgeTrainer trainer(layout, flights, options);
  std::vector<float> x(layout.dim());
  const int passes = contiguous ? 1 : static_cast<int>(flights.size());
  for (int pass = 0; pass < passes; ++pass) {
    std::ifstream in(path_);
    std::getline(in, line);
    std::int64_t row = 0;
    while (std::getline(in, line)) {
      ++row;
      if (trim(line).empty()) continue;
      split(line, cols);
      if (static_cast<int>(cols.size()) != columns_)
        throw Error(path_ + ": row " + std::to_string(row) + " has " + std::to_string(cols.size()) +
                    " columns, the header " + std::to_string(columns_));
      int k = 0;
      double label = 0.0;
      for (int c = 0; c < columns_; ++c) {
        if (c == flight_column_) continue;
        const std::string_view v = cols[c];
        double value = 0.0;
        const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), value);
        const bool is_nan = v == "nan" || v == "NaN" || v == "-nan";
        if (!is_nan && (ec != std::errc() || end != v.data() + v.size()))
          throw Error(path_ + ": row " + std::to_string(row) + ", column " + std::to_string(c + 1) +
                      ": '" + std::string(v) + "' is not a number");
        if (is_nan) value = std::numeric_limits<double>::quiet_NaN();
        if (c == label_column_)
          label = value;
        else
          x[k++] = static_cast<float>(value);
      }
      const std::string key = flight_column_ >= 0 ? std::string(cols[flight_column_]) : "all";
      const int flight = flight_index.at(key);
      if (!contiguous && flight != pass) continue;
      try {
        trainer.add(flight, x, label);
      } catch (const Error& e) {
        throw Error("row " + std::to_string(row) + " of " + std::string(e.what()));
      }
      if (row % kProgressEvery == 0 && progress) progress("read " + std::to_string(row) + " rows");
    }
  }
  TrainingResult result = trainer.finish(progress);
  result.model.training.sources = {path_};
  return result;
}

}  // namespace forestpilot
