#include "forestpilot/studio/relabel.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "forestpilot/core/error.hpp"

namespace forestpilot::studio {

namespace {

// The median time between consecutive frames of a segment: the flight's control period.
double median_period_s(const std::vector<FrameView>& views) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < views.size(); ++i)
    if (views[i].key.segment_id == views[i - 1].key.segment_id) {
      const double d = views[i].time_s - views[i - 1].time_s;
      if (d > 0 && std::isfinite(d)) dt.push_back(d);
    }
  if (dt.empty()) return 0.1;
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return std::round(dt[dt.size() / 2] * 1e6) / 1e6;  // 0.1, not 0.10000000000000142
}

}  // namespace

RelabelRecording::RelabelRecording(const std::string& path, std::string source,
                                   std::string labeller)
    : path_(path), source_(std::move(source)), labeller_(std::move(labeller)) {
  if (!std::filesystem::exists(path_))
    throw Error(path_ +
                ": no such recording; pass the .db of a flight (fly --out, or a DAgger "
                "run's iteration-N.db)");
  reader_ = std::make_unique<RecordingReader>(path_);
  if (reader_->schema_version() < kRecordingSchemaVersion)
    throw Error(path_ + ": a version-" + std::to_string(reader_->schema_version()) +
                " recording is read-only; labels go into version " +
                std::to_string(kRecordingSchemaVersion) + " recordings (record the flight again)");
  views_ = reader_->frame_views(source_);
  if (views_.empty()) throw Error(path_ + ": the recording has no frames to label");
  if (std::none_of(views_.begin(), views_.end(), [](const FrameView& v) { return v.has_image; }))
    throw Error(path_ +
                ": the recording kept no camera frames, and a person relabels what they see; "
                "record the flight with --frames jpeg");
  labelled_ = std::count_if(views_.begin(), views_.end(),
                            [](const FrameView& v) { return v.label.has_value(); });
  control_period_s_ = median_period_s(views_);
  if (const auto camera = reader_->run().camera) {
    width_ = camera->width;
    height_ = camera->height;
  }
}

RelabelRecording::~RelabelRecording() = default;

std::string RelabelRecording::name() const {
  return std::filesystem::path(path_).filename().string();
}

std::int64_t RelabelRecording::labelled() const {
  std::lock_guard lock(mutex_);
  return labelled_;
}

std::vector<FrameView> RelabelRecording::views() const {
  std::lock_guard lock(mutex_);
  return views_;
}

EncodedImage RelabelRecording::image(std::size_t i) const {
  std::lock_guard lock(mutex_);
  if (i >= views_.size())
    throw Error(path_ + ": no frame " + std::to_string(i) + " (the recording has " +
                std::to_string(views_.size()) + ")");
  return reader_->frame_image_data(views_[i].key.segment_id, views_[i].key.frame_index);
}

std::int64_t RelabelRecording::write(std::span<const std::pair<std::int64_t, double>> labels) {
  std::lock_guard lock(mutex_);
  std::vector<LabelRecord> records;
  records.reserve(labels.size());
  for (const auto& [i, value] : labels) {
    if (i < 0 || i >= static_cast<std::int64_t>(views_.size()))
      throw Error("label of frame " + std::to_string(i) + ": the recording has frames 0 to " +
                  std::to_string(views_.size() - 1));
    if (!std::isfinite(value) || value < -1.0 || value > 1.0)
      throw Error("label of frame " + std::to_string(i) +
                  ": a lateral command must be a number in [-1, 1]");
    records.push_back({views_[static_cast<std::size_t>(i)].key, value});
  }
  if (records.empty()) return labelled_;
  if (!recorder_) recorder_ = std::make_unique<Recorder>(path_, reader_->layout(), reader_->run());
  recorder_->write_labels(source_, labeller_, records);
  for (const auto& [i, value] : labels) {
    auto& v = views_[static_cast<std::size_t>(i)];
    if (!v.label) ++labelled_;
    v.label = value;
  }
  return labelled_;
}

}  // namespace forestpilot::studio
