#include "forestpilot/data/recording.hpp"

#include <sqlite3.h>

#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

static_assert(std::endian::native == std::endian::little,
              "feature BLOBs are float32 little-endian; add byte swapping for this platform");

constexpr const char* kFormat = "forestpilot-recording";

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta (
  key   TEXT PRIMARY KEY,
  value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS segments (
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
CREATE TABLE IF NOT EXISTS frames (
  segment_id           INTEGER NOT NULL REFERENCES segments (segment_id),
  frame_index          INTEGER NOT NULL,
  time_s               REAL NOT NULL,
  features             BLOB NOT NULL,
  command              REAL NOT NULL,
  expert_label         REAL,
  policy_command       REAL,
  intervention         INTEGER NOT NULL,
  x_m                  REAL NOT NULL,
  y_m                  REAL NOT NULL,
  yaw_rad              REAL NOT NULL,
  lateral_velocity_mps REAL NOT NULL,
  roll_rad             REAL NOT NULL,
  collision_obstacle   INTEGER,
  collision_kind       TEXT,
  UNIQUE (segment_id, frame_index)
);
CREATE TABLE IF NOT EXISTS frame_images (
  segment_id  INTEGER NOT NULL REFERENCES segments (segment_id),
  frame_index INTEGER NOT NULL,
  png         BLOB NOT NULL,
  PRIMARY KEY (segment_id, frame_index)
);
CREATE VIEW IF NOT EXISTS flights AS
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

// Checks that `db` is a forestpilot recording of a supported version; returns its layout.
FeatureLayout read_layout(sqlite3* db, const std::string& path) {
  std::optional<std::string> format;
  try {
    format = has_table(db, path, "meta") ? read_meta(db, path, "format") : std::nullopt;
  } catch (const Error&) {
    throw Error(path +
                ": not an SQLite database, so not a forestpilot recording; pass a database "
                "written by forestpilot");
  }
  if (format != kFormat)
    throw Error(path + ": not a forestpilot recording (no meta table with format = '" +
                std::string(kFormat) + "'); pass a database written by forestpilot");
  const std::string version = read_meta(db, path, "schema_version").value_or("?");
  if (version != std::to_string(kRecordingSchemaVersion))
    throw Error(path + ": recording schema version " + version +
                " is not supported (this forestpilot reads version " +
                std::to_string(kRecordingSchemaVersion) + ")");
  const auto layout = read_meta(db, path, "layout");
  if (!layout) throw Error(path + ": the recording has no feature layout; the file is corrupt");
  try {
    return FeatureLayout::from_json(nlohmann::json::parse(*layout), path + ": layout");
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": the recording's layout is not valid JSON (" + e.what() + ")");
  }
}

sqlite3* open_database(const std::string& path, bool create) {
  if (!create && !std::filesystem::exists(path))
    throw Error(path + ": no such recording; check the path");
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

}  // namespace

bool RecorderOptions::is_valid(std::string* error) const {
  if (png_compression < 0 || png_compression > 9) {
    if (error)
      *error = "png_compression must be in 0..9 (got " + std::to_string(png_compression) + ")";
    return false;
  }
  return true;
}

struct Recorder::Statements {
  Stmt segment, frame, image, segment_count;
};

Recorder::Recorder(const std::string& path, const FeatureLayout& layout, const RunInfo& run,
                   const RecorderOptions& options)
    : path_(path), layout_(layout), options_(options) {
  std::string why;
  if (!options_.is_valid(&why)) throw Error("recorder options: " + why);
  db_ = open_database(path, true);
  try {
    // WAL: readers see committed segments while a flight is recorded; FULL: a commit is on disk
    exec(db_, path_, "PRAGMA journal_mode = WAL");
    exec(db_, path_, "PRAGMA synchronous = FULL");
    exec(db_, path_, "PRAGMA foreign_keys = ON");
    const bool existing = has_table(db_, path_, "meta");
    if (existing) {
      const FeatureLayout stored = read_layout(db_, path_);
      if (!(stored == layout_))
        throw Error(path_ + ": the recording holds features of layout '" + stored.describe() +
                    "' but this run makes '" + layout_.describe() +
                    "'; record into a new database or use the recording's extractor settings");
    } else {
      exec(db_, path_, "BEGIN");
      exec(db_, path_, kSchema);
      write_meta(db_, path_, "format", kFormat);
      write_meta(db_, path_, "schema_version", std::to_string(kRecordingSchemaVersion));
      write_meta(db_, path_, "layout", layout_.to_json().dump());
      write_meta(db_, path_, "feature_dim", std::to_string(layout_.dim()));
      write_meta(db_, path_, "world", run.world);
      write_meta(db_, path_, "seed", std::to_string(run.seed));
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
             "INSERT INTO frames (segment_id, frame_index, time_s, features, command, "
             "expert_label, policy_command, intervention, x_m, y_m, yaw_rad, "
             "lateral_velocity_mps, roll_rad, collision_obstacle, collision_kind) "
             "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)");
    stmt_->image = Stmt(
        db_, path_, "INSERT INTO frame_images (segment_id, frame_index, png) VALUES (?1, ?2, ?3)");
    stmt_->segment_count =
        Stmt(db_, path_, "UPDATE segments SET frame_count = ?2 WHERE segment_id = ?1");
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
}

void Recorder::add_frame(const FrameRecord& f) {
  assert(segment_open_);
  if (static_cast<int>(f.features.size()) != layout_.dim())
    throw Error(path_ + ": flight " + std::to_string(flight_id_) + " frame " +
                std::to_string(f.frame_index) + " has " + std::to_string(f.features.size()) +
                " features but the recording's layout has " + std::to_string(layout_.dim()));
  for (std::size_t i = 0; i < f.features.size(); ++i)
    if (!std::isfinite(f.features[i]))
      throw Error(path_ + ": flight " + std::to_string(flight_id_) + " frame " +
                  std::to_string(f.frame_index) + ": feature " +
                  layout_.feature_name(static_cast<int>(i)) + " is not finite");
  sqlite3_stmt* s = stmt_->frame.get();
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, segment_id_);
  sqlite3_bind_int64(s, 2, f.frame_index);
  sqlite3_bind_double(s, 3, f.time_s);
  sqlite3_bind_blob(s, 4, f.features.data(), static_cast<int>(f.features.size_bytes()),
                    SQLITE_STATIC);
  sqlite3_bind_double(s, 5, f.command);
  if (f.expert_label)
    sqlite3_bind_double(s, 6, *f.expert_label);
  else
    sqlite3_bind_null(s, 6);
  if (f.policy_command)
    sqlite3_bind_double(s, 7, *f.policy_command);
  else
    sqlite3_bind_null(s, 7);
  sqlite3_bind_int(s, 8, f.intervention ? 1 : 0);
  sqlite3_bind_double(s, 9, f.state.x_m);
  sqlite3_bind_double(s, 10, f.state.y_m);
  sqlite3_bind_double(s, 11, f.state.yaw_rad);
  sqlite3_bind_double(s, 12, f.state.lateral_velocity_mps);
  sqlite3_bind_double(s, 13, f.state.roll_rad);
  if (f.collision) {
    sqlite3_bind_int64(s, 14, f.collision->obstacle_id);
    sqlite3_bind_text(s, 15, f.collision->kind.c_str(), -1, SQLITE_TRANSIENT);
  } else {
    sqlite3_bind_null(s, 14);
    sqlite3_bind_null(s, 15);
  }
  if (sqlite3_step(s) != SQLITE_DONE)
    fail(db_, path_,
         "cannot store frame " + std::to_string(f.frame_index) + " of flight " +
             std::to_string(flight_id_));
  if (options_.store_frames && !f.frame.empty()) {
    if (!cv::imencode(".png", f.frame, png_,
                      {cv::IMWRITE_PNG_COMPRESSION, options_.png_compression}))
      throw Error(path_ + ": cannot encode frame " + std::to_string(f.frame_index) + " as PNG");
    sqlite3_stmt* im = stmt_->image.get();
    sqlite3_reset(im);
    sqlite3_bind_int64(im, 1, segment_id_);
    sqlite3_bind_int64(im, 2, f.frame_index);
    sqlite3_bind_blob(im, 3, png_.data(), static_cast<int>(png_.size()), SQLITE_STATIC);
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

RecordingReader::RecordingReader(const std::string& path)
    : path_(path), db_(open_database(path, false)), layout_([&] {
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

// the WHERE clause of a sample filter over frames f joined with segments s
std::string filter_sql(const SampleFilter& filter) {
  std::string where = "WHERE 1";
  if (filter.require_label) where += " AND f.expert_label IS NOT NULL";
  if (!filter.iterations.empty()) {
    where += " AND s.iteration IN (";
    for (std::size_t i = 0; i < filter.iterations.size(); ++i) {
      if (i > 0) where += ",";
      where += std::to_string(filter.iterations[i]);
    }
    where += ")";
  }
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
  return where;
}

}  // namespace

std::vector<FlightRecord> RecordingReader::flights(const SampleFilter& filter) const {
  const std::string sql =
      "SELECT s.flight_id, MIN(s.iteration), MIN(s.world), MIN(s.seed), COUNT(DISTINCT "
      "s.segment_id), (SELECT SUM(frame_count) FROM segments WHERE flight_id = s.flight_id), "
      "COUNT(*) FROM frames f JOIN segments s ON f.segment_id = s.segment_id " +
      filter_sql(filter) + " GROUP BY s.flight_id ORDER BY s.flight_id";
  Stmt s(db_, path_, sql.c_str());
  std::vector<FlightRecord> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW) {
    sqlite3_stmt* r = s.get();
    out.push_back({sqlite3_column_int64(r, 0), sqlite3_column_int(r, 1), column_text(r, 2),
                   to_seed(sqlite3_column_int64(r, 3)), sqlite3_column_int(r, 4),
                   sqlite3_column_int64(r, 5), sqlite3_column_int64(r, 6)});
  }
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
  const std::string sql =
      "SELECT f.features, f.expert_label, f.command, s.flight_id, s.iteration, f.frame_index, "
      "f.intervention FROM frames f JOIN segments s ON f.segment_id = s.segment_id " +
      filter_sql(filter) + " ORDER BY s.flight_id, s.segment_index, f.frame_index";
  Stmt s(db_, path_, sql.c_str());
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
    visit(sample);
    ++count;
  }
  if (rc != SQLITE_DONE) fail(db_, path_, "reading the frames failed");
  return count;
}

std::vector<unsigned char> RecordingReader::frame_png(std::int64_t segment_id,
                                                      std::int64_t frame_index) const {
  Stmt s(db_, path_, "SELECT png FROM frame_images WHERE segment_id = ?1 AND frame_index = ?2");
  sqlite3_bind_int64(s.get(), 1, segment_id);
  sqlite3_bind_int64(s.get(), 2, frame_index);
  std::vector<unsigned char> out;
  if (sqlite3_step(s.get()) == SQLITE_ROW) {
    const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(s.get(), 0));
    out.assign(p, p + sqlite3_column_bytes(s.get(), 0));
  }
  return out;
}

}  // namespace forestpilot
