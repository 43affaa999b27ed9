// Flight recordings in SQLite: one database per run or dataset (schema 2: docs/recordings.md).
//
// Every flight is recorded frame by frame: the feature vector (float32 little-endian BLOB, so
// training need not recompute it), the executed command, the policy's command (absent when no
// policy flew), interventions, the vehicle's ground truth when it has one (a real drone has
// none), collisions, and optionally the camera frame (PNG or JPEG, encoded by the caller with
// encode_frame(), outside any lock). Frames are grouped into segments (part of one flight, all
// flown by one pilot in one DAgger iteration); each segment is one SQLite transaction, so a
// crash, even kill -9, loses at most the segment being recorded, never a committed one. The
// database is in WAL mode and readable with the sqlite3 shell or Python's sqlite3 and array
// modules while it is being written.
//
// Labels (what a pilot should have commanded on a frame) live apart from the frames, keyed by
// (frame, source): "expert" (the simulated expert, written with the frames while flying),
// "human" (a person, written later with write_labels()), or any other name. A frame has at most
// one label per source; training reads the labels of one source (SampleFilter::label_source).
//
//     Recorder rec("run.db", layout, {.world = "forest-7", .seed = 42, .camera = camera});
//     rec.begin_segment({.flight_id = rec.next_flight_id(), .iteration = 1, .pilot = "expert"});
//     for each frame: rec.add_frame({.frame_index = i, .features = x, .label = expert_u, ...});
//     rec.commit_segment();
//     // the next day, a person's labels of some of those frames:
//     rec.write_labels("human", "alice", labels);
//
// Version-1 recordings (labels in a frames.expert_label column, PNG images) stay readable by
// RecordingReader, which shows their labels as source "expert"; Recorder refuses to append to
// them. This layer knows nothing of the simulator: states and collisions are plain numbers and
// names.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "forestpilot/control/ground_truth.hpp"
#include "forestpilot/core/camera.hpp"
#include "forestpilot/core/validity.hpp"
#include "forestpilot/vision/layout.hpp"

struct sqlite3;

namespace forestpilot {

// Schema version every Recorder writes (meta table, key schema_version).
inline constexpr int kRecordingSchemaVersion = 2;
// Oldest schema version RecordingReader reads; versions before kRecordingSchemaVersion are
// read-only.
inline constexpr int kOldestRecordingSchemaVersion = 1;

// What a whole recording is about (stored once, in the meta table).
struct RunInfo {
  std::string world{};                 // world description or name, e.g. "forest density=0.3"
  std::uint64_t seed = 0;              // the run's seed
  std::optional<CameraSpec> camera{};  // camera the features were made with; nullopt = unknown
};

// One segment: consecutive frames of one flight, flown by one pilot in one iteration.
struct SegmentInfo {
  std::int64_t flight_id = 0;  // unique per flight in this database (Recorder::next_flight_id())
  int iteration = 0;           // DAgger iteration (1 = expert's flights)
  std::string pilot{};         // pilot in control, e.g. "expert", "policy-1", "human"
  std::string world{};         // world of this flight
  std::uint64_t seed = 0;      // the flight's seed
  double start_time_s = 0.0;   // flight time of the segment's first frame (s)
  std::string label_source = "expert";  // source of the segment's FrameRecord::label (not empty)
  std::string labeller{};               // who gave them (labels.labeller), e.g. a person's name
};

// The vehicle's ground-truth pose as recorded: the one a vehicle's GroundTruth gives.
using VehicleStateRecord = PoseTruth;

struct CollisionRecord {
  std::int64_t obstacle_id = -1;
  std::string kind{};  // e.g. "tree", "branch", "foliage"
};

struct FrameRecord {
  std::int64_t frame_index = 0;       // increasing within the flight
  double time_s = 0.0;                // flight time (s)
  std::span<const float> features{};  // layout().dim() values
  double command = 0.0;               // executed lateral command in [-1, 1]
  std::optional<double> label{};      // label of the segment's label_source (finite); none = none
  std::optional<double> policy_command{};
  bool intervention = false;                  // the expert took over on this frame
  std::optional<VehicleStateRecord> state{};  // ground truth; none on a real drone
  std::optional<CollisionRecord> collision{};
  // The camera frame, already encoded in the recorder's encoding (encode_frame() with the
  // recorder's options()); empty = no image. Must stay valid until add_frame() returns.
  std::span<const unsigned char> image{};
};

// How camera frames are stored: not at all, PNG (lossless) or JPEG (lossy, about 10x smaller).
enum class FrameEncoding { none, png, jpeg };

// "none", "png", "jpeg".
std::string to_string(FrameEncoding e);
// Parses "none", "png" or "jpeg"; throws forestpilot::Error naming `field`, the value and the
// choices otherwise.
FrameEncoding parse_frame_encoding(const std::string& name,
                                   const std::string& field = "frame encoding");

struct RecorderOptions {
  FrameEncoding frames = FrameEncoding::none;  // encoding of FrameRecord::image; none = no images
  int jpeg_quality = 90;                       // 0..100 (cv::IMWRITE_JPEG_QUALITY)
  int png_compression = 3;                     // 0..9 (cv::IMWRITE_PNG_COMPRESSION)
  Validity is_valid() const;
};

// Encodes an 8-bit BGR (or grey) camera frame into `out` as `options.frames` says (cv::imencode):
// PNG, JPEG, or nothing (out empty) for FrameEncoding::none or an empty `bgr`. Needs no
// Recorder, so callers encode outside the lock that guards a shared Recorder; `out` is
// overwritten. Throws forestpilot::Error on invalid options, a frame that is not 8-bit with 1 or
// 3 channels, or a frame OpenCV cannot encode.
void encode_frame(const cv::Mat& bgr, const RecorderOptions& options,
                  std::vector<unsigned char>& out);

struct SegmentSummary {
  std::int64_t segment_id = 0;
  std::int64_t flight_id = 0;
  std::int64_t frames = 0;
};

// A frame of a recording: its segment (SegmentRecord::segment_id) and frame index.
struct FrameKey {
  std::int64_t segment_id = 0;
  std::int64_t frame_index = 0;
};

// A label of one frame, for Recorder::write_labels().
struct LabelRecord {
  FrameKey frame{};
  double value = 0.0;  // lateral command in [-1, 1], + = left (finite)
};

class Recorder {
 public:
  // Creates `path` with the schema of kRecordingSchemaVersion, or opens an existing recording
  // to append to it. Errors (forestpilot::Error): invalid options, a file that is not a
  // forestpilot recording, a version-1 recording (read-only: read it with RecordingReader), a
  // recording of another layout, or of another camera than run.camera (when both are known).
  // For an existing file, run.world and run.seed are ignored (the file keeps its own).
  Recorder(const std::string& path, const FeatureLayout& layout, const RunInfo& run,
           const RecorderOptions& options = {});
  ~Recorder();  // a segment still open is rolled back (it never reaches the file)
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // One more than the largest flight id in the file (1 for a new file).
  std::int64_t next_flight_id() const;
  // Starts a segment (one transaction). Throws forestpilot::Error on an empty label_source.
  void begin_segment(const SegmentInfo& info);
  // Throws forestpilot::Error on a feature vector of the wrong size, a non-finite feature or
  // label, or an image when the options store none (or not in their encoding).
  void add_frame(const FrameRecord& frame);
  // Commits the open segment: from here on it survives any crash.
  SegmentSummary commit_segment();
  // Drops the open segment.
  void rollback_segment();
  bool segment_open() const { return segment_open_; }

  // Writes labels of `source` given by `labeller` to committed frames, all in one transaction
  // (all or none), replacing a label of the same source already on a frame; returns how many
  // were written. Throws forestpilot::Error naming the source, segment and frame, and writes
  // nothing, on: an empty source, a frame not in the recording, a non-finite value, or a segment
  // open at the time (commit or roll it back first).
  std::int64_t write_labels(const std::string& source, const std::string& labeller,
                            std::span<const LabelRecord> labels);

  const std::string& path() const { return path_; }
  const FeatureLayout& layout() const { return layout_; }
  const RecorderOptions& options() const { return options_; }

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
  std::string label_source_;
  std::string labeller_;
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
  std::vector<int> iterations{};         // empty = every iteration
  std::vector<std::string> pilots{};     // segments flown by these pilots only; empty = any pilot
  std::vector<std::int64_t> segments{};  // these segments only (segment_id); empty = every one
  std::vector<std::int64_t> flights{};   // these flights only (flight_id); empty = every one
  std::string label_source = "expert";   // Sample::label is this source's label
  bool require_label = true;             // only frames with a label of label_source
};

// One frame as the learner sees it.
struct Sample {
  std::span<const float> features{};
  double label = 0.0;  // label of SampleFilter::label_source; NaN when the frame has none
  double command = 0.0;
  std::int64_t flight_id = 0;
  std::int64_t segment_id = 0;
  int iteration = 0;
  std::int64_t frame_index = 0;
  bool intervention = false;
  double time_s = 0.0;                         // flight time (s)
  std::optional<double> policy_command{};      // none when no policy flew
  std::optional<VehicleStateRecord> state{};   // ground truth; none on a real drone
  std::optional<CollisionRecord> collision{};  // the frame's collision, if any
};

// A frame as a person relabelling it sees it (the studio): no feature vector.
struct FrameView {
  FrameKey key{};
  double time_s = 0.0;
  double command = 0.0;                    // executed
  std::optional<double> policy_command{};  // the policy's proposal; none when no policy flew
  std::optional<double> label{};           // the frame's label of the source asked for
  bool intervention = false;
  bool has_image = false;
};

// A stored camera frame as encoded ("jpeg" or "png").
struct EncodedImage {
  std::string encoding;
  std::vector<unsigned char> data;  // empty: the frame has no image
};

// A recording written by the ranks of an MPI job is a set of shards beside its name: rank r of N
// (0-based, as mpirun counts) writes STEM.rank-r-of-N.db for STEM.db, each with a contiguous part
// of the flights.
// recording_files(path) is `path` when it exists, else its complete set of shards in rank order
// (so that flights listed file by file are in flight order). Throws forestpilot::Error when
// neither exists, naming a missing shard.
std::string recording_shard(const std::string& path, int rank, int ranks);
std::vector<std::string> recording_files(const std::string& path);
// Removes `path` and any shards of it, with their SQLite side files and unfinished (.partial)
// versions.
void remove_recording(const std::string& path);

// How many frames have a label of one source.
struct LabelCoverage {
  std::int64_t frames = 0;    // frames (of the selected iterations)
  std::int64_t labelled = 0;  // of these, frames with a label of the source
};

class RecordingReader {
 public:
  // Opens `path` read-only; reads schema versions kOldestRecordingSchemaVersion (1) to
  // kRecordingSchemaVersion (2). Errors (forestpilot::Error): missing file, not a forestpilot
  // recording, unsupported schema version, malformed layout.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const std::string& path() const { return path_; }
  const FeatureLayout& layout() const { return layout_; }
  int schema_version() const { return version_; }
  // World, seed and camera (nullopt when the recording does not say; always for version 1).
  // Throws forestpilot::Error on a malformed camera.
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

  // Frames of `iterations` (empty = all) and how many carry a label of `source`.
  LabelCoverage label_coverage(const std::string& source,
                               const std::vector<int>& iterations = {}) const;
  // Sources with at least one label, ascending ("expert", "human", ...). Version 1: "expert"
  // when any frame has an expert_label, else none.
  std::vector<std::string> label_sources() const;

  // Every committed frame in (flight, segment, frame) order, with its label of `label_source`.
  std::vector<FrameView> frame_views(const std::string& label_source) const;
  // The stored camera frame as it is stored (not decoded); empty data when it has none.
  EncodedImage frame_image_data(std::int64_t segment_id, std::int64_t frame_index) const;

  // The stored camera frame, decoded to 8-bit BGR; empty when the frame has no image. Throws
  // forestpilot::Error naming the file, segment and frame when the stored image is corrupt.
  cv::Mat frame_image(std::int64_t segment_id, std::int64_t frame_index) const;
  // The frame recorded just before `frame_index` in its segment (the previous control step: frame
  // indices count camera frames, and a step may skip some); none at the segment's first frame.
  std::optional<std::int64_t> previous_frame_index(std::int64_t segment_id,
                                                   std::int64_t frame_index) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;  // before version_ and layout_: both are read from the open database
  int version_ = 0;
  FeatureLayout layout_;
};

}  // namespace forestpilot
