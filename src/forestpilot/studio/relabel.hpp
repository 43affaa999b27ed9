// A recording being relabelled by a person: its frames in flight order, their images as stored,
// and the person's labels written into its labels table as they come.
//
// Frames are addressed by their position in flight order (flight, segment, frame index), the
// index the page uses. Labels are written under one source (by default "human") with the
// labeller's name, each batch in one SQLite transaction: a batch is all there or not at all, and a
// frame keeps at most one label of the source (a later one replaces it). Frames nobody labelled
// have no label, never a zero. Thread-safe: the server calls it from its worker threads.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "forestpilot/data/recording.hpp"

namespace forestpilot::studio {

class RelabelRecording {
 public:
  // Opens `path` (a recording of schema 2) for relabelling. Throws forestpilot::Error naming the
  // file when it is missing, not a recording, read-only (schema 1), or has no frames or no camera
  // frames.
  RelabelRecording(const std::string& path, std::string source, std::string labeller);
  ~RelabelRecording();

  const std::string& path() const { return path_; }
  std::string name() const;  // the file name, e.g. "iteration-2.db"
  std::int64_t frames() const { return static_cast<std::int64_t>(views_.size()); }
  std::int64_t labelled() const;
  double control_period_s() const { return control_period_s_; }
  int width() const { return width_; }
  int height() const { return height_; }

  // The frames with their current labels of the source.
  std::vector<FrameView> views() const;
  // The stored image of frame `i` (as stored: JPEG or PNG); empty data when it has none. Throws
  // forestpilot::Error on an index out of range.
  EncodedImage image(std::size_t i) const;
  // Writes (index, value) labels in one transaction; returns the labelled frames after it.
  // Throws forestpilot::Error naming the first bad entry, writing nothing, on an index out of
  // range or a value that is not finite or outside [-1, 1].
  std::int64_t write(std::span<const std::pair<std::int64_t, double>> labels);

 private:
  std::string path_;
  std::string source_;
  std::string labeller_;
  mutable std::mutex mutex_;
  std::unique_ptr<RecordingReader> reader_;
  std::unique_ptr<Recorder> recorder_;  // opened at the first write
  std::vector<FrameView> views_;
  std::int64_t labelled_ = 0;
  double control_period_s_ = 0.1;
  int width_ = 0;
  int height_ = 0;
};

}  // namespace forestpilot::studio
