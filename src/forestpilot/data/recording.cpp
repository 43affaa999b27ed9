#include "forestpilot/data/recording.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core/check.hpp>
#include <opencv2/imgcodecs.hpp>
#include <utility>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

static_assert(std::endian::native == std::endian::little,
              "feature BLOBs are float32 little-endian; add byte swapping for this platform");

constexpr const char* kFormat = "forestpilot-recording";

// Schema of version 2 (docs/recordings.md). In frames, the feature BLOB comes last so that
// reading the small columns never walks the BLOB's overflow pages.
constexpr const char* kSchema = R"sql(
CREATE TABLE meta (
  key   TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
CREATE TABLE segments (
  segment_id    INTEGER PRIMARY KEY,
  flight_id     INTEGER NOT NULL,
  segment_index INTEGER NOT NULL,
  iteration     INTEGER NOT NULL,
  pilot         TEXT NOT NULL,
  world         TEXT NOT NULL,
  seed          INTEGER NOT NULL,
  start_time_s  REAL NOT NULL,
  frame_count   INTEGER NOT NULL,
  UNIQUE (flight_id, segment_index)
);
CREATE TABLE frames (
  segment_id           INTEGER NOT NULL REFERENCES segments (segment_id),
  frame_index          INTEGER NOT NULL,
  time_s               REAL NOT NULL,
  command              REAL NOT NULL,
  policy_command       REAL,
  intervention         INTEGER NOT NULL,
  x_m                  REAL,
  y_m                  REAL,
  yaw_rad              REAL,
  lateral_velocity_mps REAL,
  roll_rad             REAL,
  collision_obstacle   INTEGER,
  collision_kind       TEXT,
  features             BLOB NOT NULL,
  UNIQUE (segment_id, frame_index)
);
CREATE TABLE labels (
  segment_id  INTEGER NOT NULL,
  frame_index INTEGER NOT NULL,
  source      TEXT NOT NULL,
  value       REAL NOT NULL,
  labeller    TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (segment_id, frame_index, source),
  FOREIGN KEY (segment_id, frame_index) REFERENCES frames (segment_id, frame_index)
) WITHOUT ROWID;
CREATE TABLE frame_images (
  segment_id  INTEGER NOT NULL,
  frame_index INTEGER NOT NULL,
  encoding    TEXT NOT NULL,
  data        BLOB NOT NULL,
  PRIMARY KEY (segment_id, frame_index),
  FOREIGN KEY (segment_id, frame_index) REFERENCES frames (segment_id, frame_index)
);
CREATE VIEW flights AS
  SELECT flight_id, MIN(iteration) AS iteration, MIN(world) AS world, MIN(seed) AS seed,
         COUNT(*) AS segments, SUM(frame_count) AS frames
  FROM segments GROUP BY flight_id;
)sql";

[[noreturn]] void fail(sqlite3* db, const std::string& path, const std::string& what) {
  throw Error(path + ": " + what + " (SQLite: " + (db ? sqlite3_errmsg(db) : "no database") + ")");
}

void exec(sqlite3* db, const std::string& path, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw Error(path + ": " + msg + " while running: " + std::string(sql).substr(0, 60));
  }
}

// A prepared statement that finalizes itself.
class Stmt {
 public:
  Stmt() = default;
  Stmt(sqlite3* db, const std::string& path, const char* sql) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      fail(db, path, std::string("cannot prepare ") + sql);
  }
  Stmt(Stmt&& o) noexcept : s_(std::exchange(o.s_, nullptr)) {}
  Stmt& operator=(Stmt&& o) noexcept {
    std::swap(s_, o.s_);
    return *this;
  }
  ~Stmt() { sqlite3_finalize(s_); }
  sqlite3_stmt* get() const { return s_; }

 private:
  sqlite3_stmt* s_ = nullptr;
};

std::string column_text(sqlite3_stmt* s, int col) {
  const auto* t = sqlite3_column_text(s, col);
  return t ? reinterpret_cast<const char*>(t) : "";
}

std::optional<std::string> read_meta(sqlite3* db, const std::string& path, const char* key) {
  Stmt s(db, path, "SELECT value FROM meta WHERE key = ?1");
  sqlite3_bind_text(s.get(), 1, key, -1, SQLITE_STATIC);
  if (sqlite3_step(s.get()) == SQLITE_ROW) return column_text(s.get(), 0);
  return std::nullopt;
}

void write_meta(sqlite3* db, const std::string& path, const char* key, const std::string& value) {
  Stmt s(db, path, "INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)");
  sqlite3_bind_text(s.get(), 1, key, -1, SQLITE_STATIC);
  sqlite3_bind_text(s.get(), 2, value.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.get()) != SQLITE_DONE) fail(db, path, "cannot write the recording's metadata");
}

bool has_table(sqlite3* db, const std::string& path, const char* name) {
  Stmt s(db, path, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?1");
  sqlite3_bind_text(s.get(), 1, name, -1, SQLITE_STATIC);
  return sqlite3_step(s.get()) == SQLITE_ROW;
}

// Throws the error for a file that is not an SQLite database.
[[noreturn]] void not_a_database(const std::string& path) {
  throw Error(path +
              ": not an SQLite database, so not a forestpilot recording; pass a database "
              "written by forestpilot");
}

// True when `db` holds no table, view or index at all (a file just created, or empty).
bool is_empty_database(sqlite3* db, const std::string& path) {
  Stmt s;
  try {
    s = Stmt(db, path, "SELECT COUNT(*) FROM sqlite_master");
  } catch (const Error&) {
    if (sqlite3_errcode(db) == SQLITE_NOTADB) not_a_database(path);
    throw;
  }
  if (sqlite3_step(s.get()) != SQLITE_ROW) fail(db, path, "cannot read the database's schema");
  return sqlite3_column_int64(s.get(), 0) == 0;
}

// Checks that `db` is a forestpilot recording of a version this forestpilot reads; returns the
// version.
int read_schema_version(sqlite3* db, const std::string& path) {
  std::optional<std::string> format;
  try {
    format = has_table(db, path, "meta") ? read_meta(db, path, "format") : std::nullopt;
  } catch (const Error&) {
    not_a_database(path);
  }
  if (format != kFormat)
    throw Error(path + ": not a forestpilot recording (no meta table with format = '" +
                std::string(kFormat) + "'); pass a database written by forestpilot");
  const std::string text = read_meta(db, path, "schema_version").value_or("?");
  int version = -1;
  try {
    std::size_t used = 0;
    version = std::stoi(text, &used);
    if (used != text.size()) version = -1;
  } catch (const std::exception&) {
    version = -1;
  }
  if (version < kOldestRecordingSchemaVersion || version > kRecordingSchemaVersion)
    throw Error(path + ": recording schema version " + text +
                " is not supported (this forestpilot reads versions " +
                std::to_string(kOldestRecordingSchemaVersion) + " to " +
                std::to_string(kRecordingSchemaVersion) +
                "); read it with the forestpilot that wrote it");
  return version;
}

// The recording's feature layout (meta key layout).
FeatureLayout read_layout(sqlite3* db, const std::string& path) {
  const auto layout = read_meta(db, path, "layout");
  if (!layout) throw Error(path + ": the recording has no feature layout; the file is corrupt");
  try {
    return FeatureLayout::from_json(nlohmann::json::parse(*layout), path + ": layout");
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": the recording's layout is not valid JSON (" + e.what() + ")");
  }
}

// The recording's camera (meta key camera), nullopt when it has none.
std::optional<CameraSpec> read_camera(sqlite3* db, const std::string& path) {
  const auto text = read_meta(db, path, "camera");
  if (!text) return std::nullopt;
  try {
    return camera_from_json(nlohmann::json::parse(*text), path + ": meta camera");
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": the recording's camera is not valid JSON (" + e.what() +
                "); the file is corrupt");
  }
}

sqlite3* open_database(const std::string& path, bool create) {
  if (!create && !std::filesystem::exists(path)) {
    // no such file: say so, or that a job's ranks stored it as shards (or that one is missing)
    const std::vector<std::string> shards = recording_files(path);
    throw Error(path + ": stored as " + std::to_string(shards.size()) +
                " shards by the ranks of an MPI job (" + shards.front() +
                ", ...); open one shard, or read them together (train --data, RecordingDataset)");
  }
  sqlite3* db = nullptr;
  const int flags = create ? SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE : SQLITE_OPEN_READONLY;
  if (sqlite3_open_v2(path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw Error(path + ": cannot open the recording (" + msg + ")");
  }
  sqlite3_busy_timeout(db, 5000);
  return db;
}

std::uint64_t to_seed(sqlite3_int64 v) {
  return static_cast<std::uint64_t>(v);
}
sqlite3_int64 from_seed(std::uint64_t v) {
  return static_cast<sqlite3_int64>(v);
}

void bind_optional(sqlite3_stmt* s, int col, const std::optional<double>& v) {
  if (v)
    sqlite3_bind_double(s, col, *v);
  else
    sqlite3_bind_null(s, col);
}

// True when `image` starts with the signature of `encoding` (PNG or JPEG).
bool has_signature(std::span<const unsigned char> image, FrameEncoding encoding) {
  static constexpr unsigned char kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static constexpr unsigned char kJpeg[] = {0xff, 0xd8, 0xff};
  const auto starts_with = [&](std::span<const unsigned char> magic) {
    return image.size() >= magic.size() && std::equal(magic.begin(), magic.end(), image.begin());
  };
  switch (encoding) {
    case FrameEncoding::png:
      return starts_with(kPng);
    case FrameEncoding::jpeg:
      return starts_with(kJpeg);
    case FrameEncoding::none:
      break;
  }
  return false;
}

std::string frame_name(std::int64_t segment_id, std::int64_t frame_index) {
  return "segment " + std::to_string(segment_id) + " frame " + std::to_string(frame_index);
}

}  // namespace

std::string to_string(FrameEncoding e) {
  switch (e) {
    case FrameEncoding::none:
      return "none";
    case FrameEncoding::png:
      return "png";
    case FrameEncoding::jpeg:
      return "jpeg";
  }
  return "?";
}

FrameEncoding parse_frame_encoding(const std::string& name, const std::string& field) {
  if (name == "none") return FrameEncoding::none;
  if (name == "png") return FrameEncoding::png;
  if (name == "jpeg") return FrameEncoding::jpeg;
  throw Error(field + ": unknown frame encoding '" + name + "'; use none, png or jpeg");
}

Validity RecorderOptions::is_valid() const {
  if (frames != FrameEncoding::none && frames != FrameEncoding::png &&
      frames != FrameEncoding::jpeg)
    return Invalid{"frames", "must be none, png or jpeg"};
  if (jpeg_quality < 0 || jpeg_quality > 100)
    return Invalid{"jpeg_quality", "must be in 0..100 (got " + std::to_string(jpeg_quality) + ")"};
  if (png_compression < 0 || png_compression > 9)
    return Invalid{"png_compression",
                   "must be in 0..9 (got " + std::to_string(png_compression) + ")"};
  return {};
}

void encode_frame(const cv::Mat& bgr, const RecorderOptions& options,
                  std::vector<unsigned char>& out) {
  if (const Validity v = options.is_valid(); !v) throw Error("recorder options: " + v.message());
  out.clear();
  if (options.frames == FrameEncoding::none || bgr.empty()) return;
  if (bgr.depth() != CV_8U || (bgr.channels() != 3 && bgr.channels() != 1))
    throw Error(
        "encode_frame: the camera frame must be 8-bit BGR or grey (CV_8UC3, CV_8UC1), not " +
        cv::typeToString(bgr.type()) + "; convert it first (cv::Mat::convertTo)");
  const bool png = options.frames == FrameEncoding::png;
  const std::vector<int> params =
      png ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, options.png_compression}
          : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality};
  bool ok = false;
  try {
    ok = cv::imencode(png ? ".png" : ".jpg", bgr, out, params);
  } catch (const cv::Exception& e) {
    throw Error("encode_frame: OpenCV cannot encode the " + std::to_string(bgr.cols) + "x" +
                std::to_string(bgr.rows) + " frame as " + to_string(options.frames) + " (" +
                e.what() + ")");
  }
  if (!ok)
    throw Error("encode_frame: OpenCV cannot encode the " + std::to_string(bgr.cols) + "x" +
                std::to_string(bgr.rows) + " frame as " + to_string(options.frames));
}

struct Recorder::Statements {
  Stmt segment, frame, label, image, segment_count, frame_exists;
};

Recorder::Recorder(const std::string& path, const FeatureLayout& layout, const RunInfo& run,
                   const RecorderOptions& options)
    : path_(path), layout_(layout), options_(options) {
  if (const Validity v = options_.is_valid(); !v) throw Error("recorder options: " + v.message());
  if (run.camera && !run.camera->is_valid())
    throw Error(path_ + ": the run's camera " + run.camera->str() +
                " is invalid; pass a camera with a positive size, rate and field of view, or "
                "none");
  db_ = open_database(path, true);
  try {
    // an existing file is checked before anything is written to it
    const bool existing = !is_empty_database(db_, path_);
    if (existing) {
      const int version = read_schema_version(db_, path_);
      if (version != kRecordingSchemaVersion)
        throw Error(path_ + ": a recording of schema version " + std::to_string(version) +
                    "; version-" + std::to_string(version) +
                    " recordings are read-only (this forestpilot appends to version " +
                    std::to_string(kRecordingSchemaVersion) +
                    " only): record into a new file, and read this one as it is (train, "
                    "evaluate) or convert it by reading it and re-recording its frames");
      const FeatureLayout stored = read_layout(db_, path_);
      if (!(stored == layout_))
        throw Error(path_ + ": the recording holds features of layout '" + stored.describe() +
                    "' but this run makes '" + layout_.describe() +
                    "'; record into a new database or use the recording's extractor settings");
      const auto camera = read_camera(db_, path_);
      if (camera && run.camera && !same_camera(*camera, *run.camera))
        throw Error(path_ + ": the recording's features come from a camera of " + camera->str() +
                    " but this run's from " + run.camera->str() +
                    "; record into a new database or fly with the recording's camera");
    }
    // WAL: readers see committed segments while a flight is recorded; FULL: a commit is on disk
    exec(db_, path_, "PRAGMA journal_mode = WAL");
    exec(db_, path_, "PRAGMA synchronous = FULL");
    exec(db_, path_, "PRAGMA foreign_keys = ON");
    if (!existing) {
      exec(db_, path_, "BEGIN");
      exec(db_, path_, kSchema);
      write_meta(db_, path_, "format", kFormat);
      write_meta(db_, path_, "schema_version", std::to_string(kRecordingSchemaVersion));
      write_meta(db_, path_, "layout", layout_.to_json().dump());
      write_meta(db_, path_, "feature_dim", std::to_string(layout_.dim()));
      write_meta(db_, path_, "world", run.world);
      write_meta(db_, path_, "seed", std::to_string(run.seed));
      if (run.camera) write_meta(db_, path_, "camera", camera_to_json(*run.camera).dump());
      exec(db_, path_, "COMMIT");
    }
    stmt_ = std::make_unique<Statements>();
    stmt_->segment =
        Stmt(db_, path_,
             "INSERT INTO segments (flight_id, segment_index, iteration, pilot, world, "
             "seed, start_time_s, frame_count) VALUES (?1, (SELECT COUNT(*) FROM "
             "segments WHERE flight_id = ?1), ?2, ?3, ?4, ?5, ?6, 0)");
    stmt_->frame =
        Stmt(db_, path_,
             "INSERT INTO frames (segment_id, frame_index, time_s, command, policy_command, "
             "intervention, x_m, y_m, yaw_rad, lateral_velocity_mps, roll_rad, "
             "collision_obstacle, collision_kind, features) "
             "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)");
    stmt_->label = Stmt(db_, path_,
                        "INSERT OR REPLACE INTO labels (segment_id, frame_index, source, value, "
                        "labeller) VALUES (?1, ?2, ?3, ?4, ?5)");
    stmt_->image = Stmt(db_, path_,
                        "INSERT INTO frame_images (segment_id, frame_index, encoding, data) "
                        "VALUES (?1, ?2, ?3, ?4)");
    stmt_->segment_count =
        Stmt(db_, path_, "UPDATE segments SET frame_count = ?2 WHERE segment_id = ?1");
    stmt_->frame_exists =
        Stmt(db_, path_, "SELECT 1 FROM frames WHERE segment_id = ?1 AND frame_index = ?2");
  } catch (...) {
    stmt_.reset();
    sqlite3_close(db_);
    throw;
  }
}

Recorder::~Recorder() {
  if (segment_open_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  stmt_.reset();
  sqlite3_close(db_);
}

std::int64_t Recorder::next_flight_id() const {
  Stmt s(db_, path_, "SELECT COALESCE(MAX(flight_id), 0) + 1 FROM segments");
  sqlite3_step(s.get());
  return sqlite3_column_int64(s.get(), 0);
}

void Recorder::begin_segment(const SegmentInfo& info) {
  assert(!segment_open_);
  if (info.label_source.empty())
    throw Error(path_ + ": a segment of flight " + std::to_string(info.flight_id) +
                " with an empty label_source; name the labels' source (\"expert\", \"human\")");
  exec(db_, path_, "BEGIN IMMEDIATE");
  segment_open_ = true;
  sqlite3_stmt* s = stmt_->segment.get();
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, info.flight_id);
  sqlite3_bind_int(s, 2, info.iteration);
  sqlite3_bind_text(s, 3, info.pilot.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s, 4, info.world.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(s, 5, from_seed(info.seed));
  sqlite3_bind_double(s, 6, info.start_time_s);
  if (sqlite3_step(s) != SQLITE_DONE) {
    rollback_segment();
    fail(db_, path_, "cannot start a segment of flight " + std::to_string(info.flight_id));
  }
  segment_id_ = sqlite3_last_insert_rowid(db_);
  flight_id_ = info.flight_id;
  frames_ = 0;
  label_source_ = info.label_source;
  labeller_ = info.labeller;
}

void Recorder::add_frame(const FrameRecord& f) {
  assert(segment_open_);
  // check everything before writing anything
  const auto where = [&] {
    return path_ + ": flight " + std::to_string(flight_id_) + " frame " +
           std::to_string(f.frame_index);
  };
  if (static_cast<int>(f.features.size()) != layout_.dim())
    throw Error(where() + " has " + std::to_string(f.features.size()) +
                " features but the recording's layout has " + std::to_string(layout_.dim()));
  for (std::size_t i = 0; i < f.features.size(); ++i)
    if (!std::isfinite(f.features[i]))
      throw Error(where() + ": feature " + layout_.feature_name(static_cast<int>(i)) +
                  " is not finite");
  if (f.label && !std::isfinite(*f.label))
    throw Error(where() + ": the " + label_source_ +
                " label is not finite; pass no label (std::nullopt) instead");
  if (!f.image.empty() && options_.frames == FrameEncoding::none)
    throw Error(where() +
                " carries an image but the recorder stores none; open the Recorder with "
                "RecorderOptions::frames = png or jpeg, or pass no image");
  if (!f.image.empty() && !has_signature(f.image, options_.frames))
    throw Error(where() + ": the image is not " + to_string(options_.frames) +
                " (the recorder's encoding); encode it with encode_frame(frame, "
                "recorder.options(), bytes)");

  // the frame
  sqlite3_stmt* s = stmt_->frame.get();
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, segment_id_);
  sqlite3_bind_int64(s, 2, f.frame_index);
  sqlite3_bind_double(s, 3, f.time_s);
  sqlite3_bind_double(s, 4, f.command);
  bind_optional(s, 5, f.policy_command);
  sqlite3_bind_int(s, 6, f.intervention ? 1 : 0);
  const auto& st = f.state;
  bind_optional(s, 7, st ? std::optional(st->x_m) : std::nullopt);
  bind_optional(s, 8, st ? std::optional(st->y_m) : std::nullopt);
  bind_optional(s, 9, st ? std::optional(st->yaw_rad) : std::nullopt);
  bind_optional(s, 10, st ? std::optional(st->lateral_velocity_mps) : std::nullopt);
  bind_optional(s, 11, st ? std::optional(st->roll_rad) : std::nullopt);
  if (f.collision) {
    sqlite3_bind_int64(s, 12, f.collision->obstacle_id);
    sqlite3_bind_text(s, 13, f.collision->kind.c_str(), -1, SQLITE_TRANSIENT);
  } else {
    sqlite3_bind_null(s, 12);
    sqlite3_bind_null(s, 13);
  }
  sqlite3_bind_blob(s, 14, f.features.data(), static_cast<int>(f.features.size_bytes()),
                    SQLITE_STATIC);
  if (sqlite3_step(s) != SQLITE_DONE)
    fail(db_, path_,
         "cannot store frame " + std::to_string(f.frame_index) + " of flight " +
             std::to_string(flight_id_));

  // its label
  if (f.label) {
    sqlite3_stmt* l = stmt_->label.get();
    sqlite3_reset(l);
    sqlite3_bind_int64(l, 1, segment_id_);
    sqlite3_bind_int64(l, 2, f.frame_index);
    sqlite3_bind_text(l, 3, label_source_.c_str(), -1, SQLITE_STATIC);
    sqlite3_bind_double(l, 4, *f.label);
    sqlite3_bind_text(l, 5, labeller_.c_str(), -1, SQLITE_STATIC);
    if (sqlite3_step(l) != SQLITE_DONE)
      fail(db_, path_, "cannot store the label of frame " + std::to_string(f.frame_index));
  }

  // its image
  if (!f.image.empty()) {
    sqlite3_stmt* im = stmt_->image.get();
    sqlite3_reset(im);
    sqlite3_bind_int64(im, 1, segment_id_);
    sqlite3_bind_int64(im, 2, f.frame_index);
    const std::string encoding = to_string(options_.frames);
    sqlite3_bind_text(im, 3, encoding.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_blob(im, 4, f.image.data(), static_cast<int>(f.image.size()), SQLITE_STATIC);
    if (sqlite3_step(im) != SQLITE_DONE)
      fail(db_, path_, "cannot store the image of frame " + std::to_string(f.frame_index));
  }
  ++frames_;
}

SegmentSummary Recorder::commit_segment() {
  assert(segment_open_);
  sqlite3_stmt* s = stmt_->segment_count.get();
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, segment_id_);
  sqlite3_bind_int64(s, 2, frames_);
  if (sqlite3_step(s) != SQLITE_DONE) fail(db_, path_, "cannot close the segment");
  exec(db_, path_, "COMMIT");
  segment_open_ = false;
  return {segment_id_, flight_id_, frames_};
}

void Recorder::rollback_segment() {
  if (!segment_open_) return;
  sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  segment_open_ = false;
}

std::int64_t Recorder::write_labels(const std::string& source, const std::string& labeller,
                                    std::span<const LabelRecord> labels) {
  const auto where = [&](const LabelRecord& l) {
    return path_ + ": label of source '" + source + "' for " +
           frame_name(l.frame.segment_id, l.frame.frame_index);
  };
  if (segment_open_)
    throw Error(path_ + ": cannot write labels of source '" + source + "' while segment " +
                std::to_string(segment_id_) + " (flight " + std::to_string(flight_id_) +
                ") is open; commit or roll back the segment first");
  if (source.empty())
    throw Error(path_ + ": labels with an empty source; name their source (\"human\", ...)");
  for (const LabelRecord& l : labels)
    if (!std::isfinite(l.value))
      throw Error(where(l) + " is not finite; leave the frame unlabelled instead");
  if (labels.empty()) return 0;

  // one transaction: every label or none
  exec(db_, path_, "BEGIN IMMEDIATE");
  try {
    for (const LabelRecord& l : labels) {
      sqlite3_stmt* e = stmt_->frame_exists.get();
      sqlite3_reset(e);
      sqlite3_bind_int64(e, 1, l.frame.segment_id);
      sqlite3_bind_int64(e, 2, l.frame.frame_index);
      const int rc = sqlite3_step(e);
      if (rc == SQLITE_DONE)
        throw Error(where(l) +
                    ": no such frame in the recording; label committed frames only "
                    "(RecordingReader::for_each_sample gives their segment_id and frame_index)");
      if (rc != SQLITE_ROW) fail(db_, path_, "cannot look up " + where(l));
      sqlite3_stmt* s = stmt_->label.get();
      sqlite3_reset(s);
      sqlite3_bind_int64(s, 1, l.frame.segment_id);
      sqlite3_bind_int64(s, 2, l.frame.frame_index);
      sqlite3_bind_text(s, 3, source.c_str(), -1, SQLITE_STATIC);
      sqlite3_bind_double(s, 4, l.value);
      sqlite3_bind_text(s, 5, labeller.c_str(), -1, SQLITE_STATIC);
      if (sqlite3_step(s) != SQLITE_DONE) fail(db_, path_, "cannot store the " + where(l));
    }
    sqlite3_reset(stmt_->frame_exists.get());
    exec(db_, path_, "COMMIT");
  } catch (...) {
    sqlite3_reset(stmt_->frame_exists.get());
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  return static_cast<std::int64_t>(labels.size());
}

RecordingReader::RecordingReader(const std::string& path)
    : path_(path),
      db_(open_database(path, false)),
      version_([&] {
        try {
          return read_schema_version(db_, path_);
        } catch (...) {
          sqlite3_close(db_);
          throw;
        }
      }()),
      layout_([&] {
        try {
          return read_layout(db_, path_);
        } catch (...) {
          sqlite3_close(db_);
          throw;
        }
      }()) {}

RecordingReader::~RecordingReader() {
  sqlite3_close(db_);
}

RunInfo RecordingReader::run() const {
  RunInfo r;
  r.world = read_meta(db_, path_, "world").value_or("");
  r.seed = std::stoull(read_meta(db_, path_, "seed").value_or("0"));
  r.camera = read_camera(db_, path_);
  return r;
}

std::vector<SegmentRecord> RecordingReader::segments() const {
  Stmt s(
      db_, path_,
      "SELECT segment_id, flight_id, segment_index, iteration, pilot, world, seed, start_time_s, "
      "frame_count FROM segments ORDER BY flight_id, segment_index");
  std::vector<SegmentRecord> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW) {
    sqlite3_stmt* r = s.get();
    out.push_back({sqlite3_column_int64(r, 0), sqlite3_column_int64(r, 1), sqlite3_column_int(r, 2),
                   sqlite3_column_int(r, 3), column_text(r, 4), column_text(r, 5),
                   to_seed(sqlite3_column_int64(r, 6)), sqlite3_column_double(r, 7),
                   sqlite3_column_int64(r, 8)});
  }
  return out;
}

namespace {

// The frames f (joined with their segments s) passing a sample filter, and the label of the
// filter's source: "FROM ... WHERE ..." and the label's SQL expression. Version 2 joins the labels
// l of the source bound to ?1 (on their primary key); version 1 has the expert's labels only, in
// the frames' expert_label column, and uses no parameter.
struct FramesSql {
  std::string from_where;
  std::string label;
  bool binds_source = false;
};

// " AND column IN (1,2,3)" for a non-empty list of numbers; "" for an empty one.
template <typename Number>
std::string numbers_in(const std::string& and_column, const std::vector<Number>& values) {
  if (values.empty()) return "";
  std::string sql = and_column + " IN (";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i > 0) sql += ",";
    sql += std::to_string(values[i]);
  }
  return sql + ")";
}

FramesSql frames_sql(int version, const SampleFilter& filter) {
  FramesSql q;
  // CROSS JOIN fixes the loop order (SQLite never reorders it): segments in (flight, segment)
  // order, their frames by index, each frame's label by primary key; so rows come out in the
  // order asked for, one at a time, without sorting (a sort would hold every feature vector)
  q.from_where = "FROM segments s CROSS JOIN frames f ON f.segment_id = s.segment_id";
  std::string where = " WHERE 1";
  if (version >= 2) {
    q.from_where += filter.require_label ? " CROSS JOIN" : " LEFT JOIN";
    q.from_where +=
        " labels l ON l.segment_id = f.segment_id AND l.frame_index = f.frame_index AND "
        "l.source = ?1";
    q.label = "l.value";
    q.binds_source = true;
  } else {
    q.label = filter.label_source == "expert" ? "f.expert_label" : "NULL";
    if (filter.require_label) where += " AND " + q.label + " IS NOT NULL";
  }
  where += numbers_in(" AND s.iteration", filter.iterations);
  where += numbers_in(" AND s.segment_id", filter.segments);
  where += numbers_in(" AND s.flight_id", filter.flights);
  if (!filter.pilots.empty()) {
    where += " AND s.pilot IN (";
    for (std::size_t i = 0; i < filter.pilots.size(); ++i) {
      if (i > 0) where += ",";
      where += "'";
      for (char c : filter.pilots[i]) where += c == '\'' ? std::string("''") : std::string(1, c);
      where += "'";
    }
    where += ")";
  }
  q.from_where += where;
  return q;
}

// Prepares `sql` over frames_sql() and binds the label source when it takes one.
Stmt prepare(sqlite3* db, const std::string& path, const std::string& sql, const FramesSql& q,
             const SampleFilter& filter) {
  Stmt s(db, path, sql.c_str());
  if (q.binds_source)
    sqlite3_bind_text(s.get(), 1, filter.label_source.c_str(), -1, SQLITE_TRANSIENT);
  return s;
}

}  // namespace

std::vector<FlightRecord> RecordingReader::flights(const SampleFilter& filter) const {
  const FramesSql q = frames_sql(version_, filter);
  const std::string sql =
      "SELECT s.flight_id, MIN(s.iteration), MIN(s.world), MIN(s.seed), COUNT(DISTINCT "
      "s.segment_id), (SELECT SUM(frame_count) FROM segments WHERE flight_id = s.flight_id), "
      "COUNT(*) " +
      q.from_where + " GROUP BY s.flight_id ORDER BY s.flight_id";
  Stmt s = prepare(db_, path_, sql, q, filter);
  std::vector<FlightRecord> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    sqlite3_stmt* r = s.get();
    out.push_back({sqlite3_column_int64(r, 0), sqlite3_column_int(r, 1), column_text(r, 2),
                   to_seed(sqlite3_column_int64(r, 3)), sqlite3_column_int(r, 4),
                   sqlite3_column_int64(r, 5), sqlite3_column_int64(r, 6)});
  }
  if (rc != SQLITE_DONE) fail(db_, path_, "reading the flights failed");
  return out;
}

std::vector<int> RecordingReader::iterations() const {
  Stmt s(db_, path_, "SELECT DISTINCT iteration FROM segments ORDER BY iteration");
  std::vector<int> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW) out.push_back(sqlite3_column_int(s.get(), 0));
  return out;
}

std::int64_t RecordingReader::for_each_sample(
    const SampleFilter& filter, const std::function<void(const Sample&)>& visit) const {
  const FramesSql q = frames_sql(version_, filter);
  const std::string sql = "SELECT f.features, " + q.label +
                          ", f.command, s.flight_id, s.iteration, f.frame_index, "
                          "f.intervention, s.segment_id, f.time_s, f.policy_command, f.x_m, f.y_m, "
                          "f.yaw_rad, f.lateral_velocity_mps, f.roll_rad, f.collision_obstacle, "
                          "f.collision_kind " +
                          q.from_where + " ORDER BY s.flight_id, s.segment_index, f.frame_index";
  Stmt s = prepare(db_, path_, sql, q, filter);
  const int d = layout_.dim();
  std::vector<float> buffer(d);  // BLOBs need not be aligned for float
  std::int64_t count = 0;
  int rc = 0;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    sqlite3_stmt* r = s.get();
    Sample sample;
    sample.flight_id = sqlite3_column_int64(r, 3);
    sample.iteration = sqlite3_column_int(r, 4);
    sample.frame_index = sqlite3_column_int64(r, 5);
    sample.segment_id = sqlite3_column_int64(r, 7);
    const auto where = [&] {
      return path_ + ": flight " + std::to_string(sample.flight_id) + " frame " +
             std::to_string(sample.frame_index);
    };
    const void* blob = sqlite3_column_blob(r, 0);
    const int bytes = sqlite3_column_bytes(r, 0);
    if (bytes != d * static_cast<int>(sizeof(float)))
      throw Error(where() + " has " + std::to_string(bytes / 4) +
                  " features but the recording's layout has " + std::to_string(d) +
                  "; the file is corrupt");
    std::memcpy(buffer.data(), blob, bytes);
    for (int i = 0; i < d; ++i)
      if (!std::isfinite(buffer[i]))
        throw Error(where() + ": feature " + layout_.feature_name(i) +
                    " is not finite (NaN or Inf); drop the flight or re-extract its features");
    sample.features = buffer;
    sample.label = sqlite3_column_type(r, 1) == SQLITE_NULL
                       ? std::numeric_limits<double>::quiet_NaN()
                       : sqlite3_column_double(r, 1);
    sample.command = sqlite3_column_double(r, 2);
    sample.intervention = sqlite3_column_int(r, 6) != 0;
    sample.time_s = sqlite3_column_double(r, 8);
    if (sqlite3_column_type(r, 9) != SQLITE_NULL)
      sample.policy_command = sqlite3_column_double(r, 9);
    if (sqlite3_column_type(r, 10) != SQLITE_NULL)
      sample.state = VehicleStateRecord{sqlite3_column_double(r, 10), sqlite3_column_double(r, 11),
                                        sqlite3_column_double(r, 12), sqlite3_column_double(r, 13),
                                        sqlite3_column_double(r, 14)};
    if (sqlite3_column_type(r, 15) != SQLITE_NULL) {
      const auto* kind = reinterpret_cast<const char*>(sqlite3_column_text(r, 16));
      sample.collision = CollisionRecord{sqlite3_column_int64(r, 15), kind ? kind : ""};
    }
    visit(sample);
    ++count;
  }
  if (rc != SQLITE_DONE) fail(db_, path_, "reading the frames failed");
  return count;
}

LabelCoverage RecordingReader::label_coverage(const std::string& source,
                                              const std::vector<int>& iterations) const {
  SampleFilter filter;
  filter.iterations = iterations;
  filter.label_source = source;
  filter.require_label = false;
  const FramesSql q = frames_sql(version_, filter);
  Stmt s =
      prepare(db_, path_, "SELECT COUNT(*), COUNT(" + q.label + ") " + q.from_where, q, filter);
  if (sqlite3_step(s.get()) != SQLITE_ROW) fail(db_, path_, "counting the labels failed");
  return {sqlite3_column_int64(s.get(), 0), sqlite3_column_int64(s.get(), 1)};
}

std::vector<std::string> RecordingReader::label_sources() const {
  Stmt s(db_, path_,
         version_ >= 2 ? "SELECT DISTINCT source FROM labels ORDER BY source"
                       : "SELECT 'expert' FROM frames WHERE expert_label IS NOT NULL LIMIT 1");
  std::vector<std::string> out;
  int rc = 0;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) out.push_back(column_text(s.get(), 0));
  if (rc != SQLITE_DONE) fail(db_, path_, "reading the label sources failed");
  return out;
}

std::vector<FrameView> RecordingReader::frame_views(const std::string& label_source) const {
  const bool images = has_table(db_, path_, "frame_images");
  const std::string label =
      version_ >= 2 ? "(SELECT value FROM labels l WHERE l.segment_id = f.segment_id AND "
                      "l.frame_index = f.frame_index AND l.source = ?1)"
                    : (label_source == "expert" ? "f.expert_label" : "NULL");
  const std::string image = images ? "EXISTS (SELECT 1 FROM frame_images i WHERE i.segment_id = "
                                     "f.segment_id AND i.frame_index = f.frame_index)"
                                   : "0";
  const std::string sql =
      "SELECT f.segment_id, f.frame_index, f.time_s, f.command, "
      "f.policy_command, f.intervention, " +
      label + ", " + image +
      " FROM segments s CROSS JOIN frames f ON f.segment_id = s.segment_id "
      "ORDER BY s.flight_id, s.segment_index, f.frame_index";
  Stmt s(db_, path_, sql.c_str());
  if (version_ >= 2) sqlite3_bind_text(s.get(), 1, label_source.c_str(), -1, SQLITE_TRANSIENT);
  std::vector<FrameView> out;
  int rc = 0;
  auto optional_column = [](sqlite3_stmt* r, int col) -> std::optional<double> {
    if (sqlite3_column_type(r, col) == SQLITE_NULL) return std::nullopt;
    return sqlite3_column_double(r, col);
  };
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    sqlite3_stmt* r = s.get();
    FrameView v;
    v.key = {sqlite3_column_int64(r, 0), sqlite3_column_int64(r, 1)};
    v.time_s = sqlite3_column_double(r, 2);
    v.command = sqlite3_column_double(r, 3);
    v.policy_command = optional_column(r, 4);
    v.intervention = sqlite3_column_int(r, 5) != 0;
    v.label = optional_column(r, 6);
    v.has_image = sqlite3_column_int(r, 7) != 0;
    out.push_back(v);
  }
  if (rc != SQLITE_DONE) fail(db_, path_, "reading the frames failed");
  return out;
}

EncodedImage RecordingReader::frame_image_data(std::int64_t segment_id,
                                               std::int64_t frame_index) const {
  EncodedImage out;
  if (!has_table(db_, path_, "frame_images")) return out;
  Stmt s(db_, path_,
         version_ >= 2 ? "SELECT encoding, data FROM frame_images WHERE segment_id = ?1 AND "
                         "frame_index = ?2"
                       : "SELECT 'png', png FROM frame_images WHERE segment_id = ?1 AND "
                         "frame_index = ?2");
  sqlite3_bind_int64(s.get(), 1, segment_id);
  sqlite3_bind_int64(s.get(), 2, frame_index);
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return out;
  if (rc != SQLITE_ROW)
    fail(db_, path_, "cannot read the image of " + frame_name(segment_id, frame_index));
  out.encoding = column_text(s.get(), 0);
  const auto* data = static_cast<const unsigned char*>(sqlite3_column_blob(s.get(), 1));
  out.data.assign(data, data + sqlite3_column_bytes(s.get(), 1));
  return out;
}

std::optional<std::int64_t> RecordingReader::previous_frame_index(std::int64_t segment_id,
                                                                  std::int64_t frame_index) const {
  Stmt s(db_, path_,
         "SELECT MAX(frame_index) FROM frames WHERE segment_id = ?1 AND frame_index < ?2");
  sqlite3_bind_int64(s.get(), 1, segment_id);
  sqlite3_bind_int64(s.get(), 2, frame_index);
  if (sqlite3_step(s.get()) != SQLITE_ROW)
    fail(db_, path_, "cannot read the frame before " + frame_name(segment_id, frame_index));
  if (sqlite3_column_type(s.get(), 0) == SQLITE_NULL) return std::nullopt;
  return sqlite3_column_int64(s.get(), 0);
}

cv::Mat RecordingReader::frame_image(std::int64_t segment_id, std::int64_t frame_index) const {
  if (!has_table(db_, path_, "frame_images")) return {};
  Stmt s(db_, path_,
         version_ >= 2 ? "SELECT data FROM frame_images WHERE segment_id = ?1 AND frame_index = ?2"
                       : "SELECT png FROM frame_images WHERE segment_id = ?1 AND frame_index = ?2");
  sqlite3_bind_int64(s.get(), 1, segment_id);
  sqlite3_bind_int64(s.get(), 2, frame_index);
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return {};
  if (rc != SQLITE_ROW)
    fail(db_, path_, "cannot read the image of " + frame_name(segment_id, frame_index));
  const int bytes = sqlite3_column_bytes(s.get(), 0);
  const void* data = sqlite3_column_blob(s.get(), 0);
  cv::Mat image;
  if (bytes > 0) {
    try {
      // imdecode only reads the buffer it is given
      const cv::Mat encoded(1, bytes, CV_8U, const_cast<void*>(data));
      image = cv::imdecode(encoded, cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      image.release();
    }
  }
  if (image.empty())
    throw Error(path_ + ": the stored image of " + frame_name(segment_id, frame_index) +
                " cannot be decoded (" + std::to_string(bytes) + " bytes); the file is corrupt");
  return image;
}

namespace {

// The shards of `path` beside it: (rank, ranks, file), of any job.
struct ShardFile {
  int index = 0, of = 0;
  std::string path;
};

std::vector<ShardFile> shards_of(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const std::string prefix = p.stem().string() + ".rank-";
  std::vector<ShardFile> found;
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || name.size() < 3 || name.substr(name.size() - 3) != ".db")
      continue;
    int index = 0, of = 0;
    char tail = 0;
    const std::string rest = name.substr(prefix.size());
    if (std::sscanf(rest.c_str(), "%d-of-%d.d%c", &index, &of, &tail) != 3 || tail != 'b' ||
        rest != std::to_string(index) + "-of-" + std::to_string(of) + ".db")
      continue;
    found.push_back({index, of, entry.path().string()});
  }
  std::sort(found.begin(), found.end(),
            [](const ShardFile& a, const ShardFile& b) { return a.index < b.index; });
  return found;
}

}  // namespace

std::string recording_shard(const std::string& path, int rank, int ranks) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + ".rank-" + std::to_string(rank) + "-of-" +
                             std::to_string(ranks) + ".db"))
      .string();
}

std::vector<std::string> recording_files(const std::string& path) {
  if (std::filesystem::exists(path)) return {path};
  const std::vector<ShardFile> shards = shards_of(path);
  if (shards.empty()) throw Error(path + ": no such recording (nor shards of one); check the path");
  const int of = shards.front().of;
  std::vector<std::string> files;
  for (int index = 0; index < of; ++index) {
    const auto it = std::find_if(shards.begin(), shards.end(), [&](const ShardFile& s) {
      return s.index == index && s.of == of;
    });
    if (it == shards.end())
      throw Error(path + ": the part of rank " + std::to_string(index) + " of " +
                  std::to_string(of) + " (" + recording_shard(path, index, of) +
                  ") is missing: that rank did not finish it, or the file was moved; put it back, "
                  "or fly the stage again (a DAgger run: --resume)");
    files.push_back(it->path);
  }
  for (const auto& s : shards)
    if (s.of != of)
      throw Error(path + ": shards of jobs of " + std::to_string(of) + " and " +
                  std::to_string(s.of) + " ranks lie beside it (" + s.path +
                  "); remove the set that does not belong");
  return files;
}

void remove_recording(const std::string& path) {
  std::vector<std::string> files = {path};
  for (const auto& s : shards_of(path)) files.push_back(s.path);
  // unfinished shards: STEM.rank-R-of-N.db.partial
  namespace fs = std::filesystem;
  const fs::path p(path);
  const std::string prefix = p.stem().string() + ".rank-";
  std::error_code ec;
  for (const auto& entry :
       fs::directory_iterator(p.has_parent_path() ? p.parent_path() : fs::path("."), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.find(".db.partial") != std::string::npos)
      fs::remove(entry.path(), ec);
  }
  for (const auto& f : files)
    for (const char* suffix : {"", "-wal", "-shm", ".partial", ".partial-wal", ".partial-shm"})
      fs::remove(f + suffix, ec);
}

}  // namespace forestpilot
