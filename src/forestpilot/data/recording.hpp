// Flight recordings in SQLite: one database per run or dataset (schema: docs/recordings.md).
//
// Every flight is recorded frame by frame: the feature vector (float32 little-endian BLOB, so
// training need not recompute it), the executed command, the expert's label and the policy's
// command (either may be absent), interventions, the vehicle state, collisions, and optionally
// the camera frame as PNG. Frames are grouped into segments (part of one flight, all flown by one
// pilot in one DAgger iteration); each segment is one SQLite transaction, so a crash, even kill -9,
// loses at most the segment being recorded, never a committed one. The database is in WAL mode and
// readable with the sqlite3 shell or Python's sqlite3 and array modules while it is being written.
//
//     Recorder rec("run.db", layout, {.world = "forest-7", .seed = 42});
//     rec.begin_segment({.flight_id = rec.next_flight_id(), .iteration = 1, .pilot = "expert",
//     ...}); for each frame: rec.add_frame(frame); rec.commit_segment();
//
// This layer knows nothing of the simulator: states and collisions are plain numbers and names.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/vision/layout.hpp"

struct sqlite3;

namespace forestpilot {

// Schema version written to and required from every recording (meta table, key schema_version).
inline constexpr int kRecordingSchemaVersion = 1;

// What a whole recording is about (stored once, in the meta table).
struct RunInfo {
  std::string world{};     // world description or name, e.g. "forest density=0.3"
  std::uint64_t seed = 0;  // the run's seed
};

// One segment: consecutive frames of one flight, flown by one pilot in one iteration.
struct SegmentInfo {
  std::int64_t flight_id = 0;  // unique per flight in this database (Recorder::next_flight_id())
  int iteration = 0;           // DAgger iteration (1 = expert's flights)
  std::string pilot{};         // pilot in control, e.g. "expert", "policy-1", "human"
  std::string world{};         // world of this flight
  std::uint64_t seed = 0;      // the flight's seed
  double start_time_s = 0.0;   // flight time of the segment's first frame (s)
};

struct VehicleStateRecord {
  double x_m = 0.0;  // world frame (REP 103: x forward, y left)
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double lateral_velocity_mps = 0.0;  // body y, positive to the left
  double roll_rad = 0.0;
};

struct CollisionRecord {
  std::int64_t obstacle_id = -1;
  std::string kind{};  // e.g. "trunk", "branch", "ground"
};

struct FrameRecord {
  std::int64_t frame_index = 0;       // increasing within the flight
  double time_s = 0.0;                // flight time (s)
  std::span<const float> features{};  // layout().dim() values
  double command = 0.0;               // executed lateral command in [-1, 1]
  std::optional<double> expert_label{};
  std::optional<double> policy_command{};
  bool intervention = false;  // the expert took over on this frame
  VehicleStateRecord state{};
  std::optional<CollisionRecord> collision{};
  cv::Mat frame{};  // 8-bit BGR camera frame, stored as PNG when the options say so; may be empty
};

struct RecorderOptions {
  bool store_frames = false;  // PNG of every frame with a non-empty FrameRecord::frame
  int png_compression = 3;    // 0..9 (cv::IMWRITE_PNG_COMPRESSION)
  bool is_valid(std::string* error) const;
};

struct SegmentSummary {
  std::int64_t segment_id = 0;
  std::int64_t flight_id = 0;
  std::int64_t frames = 0;
};

class Recorder {
 public:
  // Creates `path` with its schema or opens an existing recording to append to it. An existing
  // file must be a forestpilot recording of the same layout (forestpilot::Error otherwise).
  Recorder(const std::string& path, const FeatureLayout& layout, const RunInfo& run,
           const RecorderOptions& options = {});
  ~Recorder();  // a segment still open is rolled back (it never reaches the file)
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // One more than the largest flight id in the file (1 for a new file).
  std::int64_t next_flight_id() const;
  void begin_segment(const SegmentInfo& info);
  // Throws forestpilot::Error on a feature vector of the wrong size or a non-finite value.
  void add_frame(const FrameRecord& frame);
  // Commits the open segment: from here on it survives any crash.
  SegmentSummary commit_segment();
  // Drops the open segment.
  void rollback_segment();
  bool segment_open() const { return segment_open_; }

  const std::string& path() const { return path_; }
  const FeatureLayout& layout() const { return layout_; }

 private:
  struct Statements;
  std::string path_;
  FeatureLayout layout_;
  RecorderOptions options_;
  sqlite3* db_ = nullptr;
  std::unique_ptr<Statements> stmt_;
  bool segment_open_ = false;
  std::int64_t segment_id_ = 0;
  std::int64_t flight_id_ = 0;
  std::int64_t frames_ = 0;
  std::vector<unsigned char> png_;
};

// A committed segment as stored.
struct SegmentRecord {
  std::int64_t segment_id = 0;
  std::int64_t flight_id = 0;
  int segment_index = 0;
  int iteration = 0;
  std::string pilot;
  std::string world;
  std::uint64_t seed = 0;
  double start_time_s = 0.0;
  std::int64_t frames = 0;
};

// A flight: all its committed segments.
struct FlightRecord {
  std::int64_t flight_id = 0;
  int iteration = 0;  // of its first segment
  std::string world;
  std::uint64_t seed = 0;
  int segments = 0;
  std::int64_t frames = 0;
  std::int64_t samples = 0;  // frames passing the filter it was listed with
};

struct SampleFilter {
  std::vector<int> iterations{};      // empty = every iteration
  std::vector<std::string> pilots{};  // segments flown by these pilots only; empty = any pilot
  bool require_label = true;          // only frames with an expert label
};

// One frame as the learner sees it.
struct Sample {
  std::span<const float> features{};
  double label = 0.0;  // expert label; NaN when absent
  double command = 0.0;
  std::int64_t flight_id = 0;
  int iteration = 0;
  std::int64_t frame_index = 0;
  bool intervention = false;
};

class RecordingReader {
 public:
  // Opens `path` read-only. Errors (forestpilot::Error): missing file, not a forestpilot
  // recording, unsupported schema version, malformed layout.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const std::string& path() const { return path_; }
  const FeatureLayout& layout() const { return layout_; }
  RunInfo run() const;

  // Committed segments in (flight, segment) order; flights with the samples passing `filter`
  // (flights with none are left out); the iterations present, ascending.
  std::vector<SegmentRecord> segments() const;
  std::vector<FlightRecord> flights(const SampleFilter& filter = {}) const;
  std::vector<int> iterations() const;

  // Streams the frames passing `filter` in (flight, segment, frame) order, one at a time, without
  // loading the recording into memory; returns how many were visited. Throws forestpilot::Error
  // naming the file, flight and frame on a feature vector of the wrong size or a non-finite value.
  std::int64_t for_each_sample(const SampleFilter& filter,
                               const std::function<void(const Sample&)>& visit) const;

  // The stored PNG of a frame (empty when frames were not stored).
  std::vector<unsigned char> frame_png(std::int64_t segment_id, std::int64_t frame_index) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;  // before layout_: the layout is read from the open database
  FeatureLayout layout_;
};

}  // namespace forestpilot
