// Tests src/forestpilot/data/recording.cpp.
#include "forestpilot/data/recording.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

FeatureLayout tiny_layout() {
  return FeatureLayout(2, 1, {{"a", 3, true}, {"b", 2, false}});
}

// every file a test made, removed (with its -wal and -shm) when the suite ends
std::vector<std::string>& created_files() {
  static std::vector<std::string> files;
  return files;
}

class RemoveCreatedFiles : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ignored;
    for (const auto& f : created_files())
      for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(f + ext, ignored);
  }
};
[[maybe_unused]] ::testing::Environment* const kRemoveCreatedFiles =
    ::testing::AddGlobalTestEnvironment(new RemoveCreatedFiles);

std::string fresh_path(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() /
                 ("forestpilot_recording_" + std::to_string(::getpid()) + "_" + name + ".db");
  for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(p.string() + ext);
  created_files().push_back(p.string());
  return p.string();
}

// frame i of flight f: features and labels derived from (f, i) so a reader can check them
std::vector<float> features_of(std::int64_t flight, std::int64_t i) {
  std::vector<float> x(8);
  for (int k = 0; k < 8; ++k) x[k] = static_cast<float>(flight * 1000 + i + 0.125 * k);
  return x;
}

void record_segment(Recorder& rec, std::int64_t flight, int iteration, std::int64_t first,
                    std::int64_t count, bool commit = true) {
  rec.begin_segment({.flight_id = flight,
                     .iteration = iteration,
                     .pilot = iteration == 1 ? "expert" : "policy",
                     .world = "forest-" + std::to_string(flight),
                     .seed = 7000 + static_cast<std::uint64_t>(flight),
                     .start_time_s = 0.1 * static_cast<double>(first)});
  for (std::int64_t i = first; i < first + count; ++i) {
    const auto x = features_of(flight, i);
    FrameRecord f;
    f.frame_index = i;
    f.time_s = 0.1 * static_cast<double>(i);
    f.features = x;
    f.command = 0.5;
    if (i % 4 != 3) f.expert_label = 0.01 * static_cast<double>(i);  // every 4th unlabelled
    f.policy_command = iteration > 1 ? std::optional<double>(-0.25) : std::nullopt;
    f.intervention = i == 5;
    f.state = {1.0 * static_cast<double>(i), -0.5, 0.1, 0.2, 0.01};
    if (i == 6) f.collision = CollisionRecord{42, "trunk"};
    rec.add_frame(f);
  }
  if (commit) rec.commit_segment();
}

TEST(Recording, RoundTripsEveryField) {
  const std::string path = fresh_path("roundtrip");
  {
    Recorder rec(path, tiny_layout(), {.world = "forest", .seed = 99});
    EXPECT_EQ(rec.next_flight_id(), 1);
    record_segment(rec, 1, 1, 0, 10);
    record_segment(rec, 1, 1, 10, 6);
    record_segment(rec, 2, 2, 0, 8);
    EXPECT_EQ(rec.next_flight_id(), 3);
  }
  const RecordingReader reader(path);
  EXPECT_EQ(reader.layout(), tiny_layout());
  EXPECT_EQ(reader.run().world, "forest");
  EXPECT_EQ(reader.run().seed, 99u);
  const auto segments = reader.segments();
  ASSERT_EQ(segments.size(), 3u);
  EXPECT_EQ(segments[1].segment_index, 1);
  EXPECT_EQ(segments[1].frames, 6);
  EXPECT_EQ(segments[2].pilot, "policy");
  EXPECT_EQ(segments[2].seed, 7002u);
  EXPECT_EQ(reader.iterations(), (std::vector<int>{1, 2}));
  const auto flights = reader.flights();
  ASSERT_EQ(flights.size(), 2u);
  EXPECT_EQ(flights[0].frames, 16);
  EXPECT_EQ(flights[0].samples, 12);  // 4 unlabelled of 16
  EXPECT_EQ(flights[0].segments, 2);

  std::int64_t expected_index = 0, seen = 0;
  reader.for_each_sample({.iterations = {1}, .require_label = false}, [&](const Sample& s) {
    EXPECT_EQ(s.flight_id, 1);
    EXPECT_EQ(s.frame_index, expected_index);
    const auto x = features_of(1, expected_index);
    EXPECT_TRUE(std::equal(x.begin(), x.end(), s.features.begin()));
    if (expected_index % 4 == 3)
      EXPECT_TRUE(std::isnan(s.label));
    else
      EXPECT_EQ(s.label, 0.01 * static_cast<double>(expected_index));
    EXPECT_EQ(s.intervention, expected_index == 5);
    ++expected_index;
    ++seen;
  });
  EXPECT_EQ(seen, 16);
  EXPECT_EQ(reader.for_each_sample({}, [](const Sample&) {}), 12 + 6);
}

TEST(Recording, StoresFramesAsPngWhenAsked) {
  const std::string path = fresh_path("png");
  cv::Mat image(12, 16, CV_8UC3, cv::Scalar(10, 200, 30));
  image.at<cv::Vec3b>(3, 4) = {1, 2, 3};
  {
    Recorder rec(path, tiny_layout(), {}, {.store_frames = true});
    rec.begin_segment({.flight_id = 1, .iteration = 1, .pilot = "expert"});
    const std::vector<float> x(8, 0.5f);
    rec.add_frame({.frame_index = 0, .features = x, .frame = image});
    rec.add_frame({.frame_index = 1, .features = x});  // no image
    rec.commit_segment();
  }
  const RecordingReader reader(path);
  const auto png = reader.frame_png(reader.segments()[0].segment_id, 0);
  ASSERT_FALSE(png.empty());
  const cv::Mat back = cv::imdecode(png, cv::IMREAD_COLOR);
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
  EXPECT_TRUE(reader.frame_png(reader.segments()[0].segment_id, 1).empty());
}

TEST(Recording, UncommittedSegmentIsNotInTheFile) {
  const std::string path = fresh_path("rollback");
  {
    Recorder rec(path, tiny_layout(), {});
    record_segment(rec, 1, 1, 0, 5);
    record_segment(rec, 2, 1, 0, 5, /*commit=*/false);  // destroyed while open
  }
  const RecordingReader reader(path);
  EXPECT_EQ(reader.segments().size(), 1u);
  EXPECT_EQ(reader.for_each_sample({.require_label = false}, [](const Sample&) {}), 5);
}

TEST(Recording, SurvivesTheRecorderBeingKilledMidSegment) {
  const std::string path = fresh_path("kill");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // child: two committed segments, then a third left open until it is killed
    try {
      Recorder rec(path, tiny_layout(), {.world = "kill", .seed = 1});
      record_segment(rec, 1, 1, 0, 50);
      record_segment(rec, 1, 1, 50, 50);
      record_segment(rec, 2, 1, 0, 30, /*commit=*/false);
      const char byte = 1;
      if (::write(ready[1], &byte, 1) != 1) ::_exit(2);
      while (true) ::pause();
    } catch (...) {
      ::_exit(3);
    }
  }
  ::close(ready[1]);
  char byte = 0;
  ASSERT_EQ(::read(ready[0], &byte, 1), 1) << "the recording child died before it was ready";
  ::close(ready[0]);
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));

  // every committed segment is readable, the open one is not there
  const RecordingReader reader(path);
  const auto segments = reader.segments();
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_EQ(segments[0].frames + segments[1].frames, 100);
  std::int64_t expected = 0;
  const std::int64_t n = reader.for_each_sample({.require_label = false}, [&](const Sample& s) {
    EXPECT_EQ(s.flight_id, 1);
    EXPECT_EQ(s.frame_index, expected);
    EXPECT_EQ(s.features[7], features_of(1, expected)[7]);
    ++expected;
  });
  EXPECT_EQ(n, 100);
  // and the file is sound
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "ok");
  sqlite3_finalize(s);
  sqlite3_close(db);
  // a recorder reopening the file appends after the committed flights
  Recorder again(path, tiny_layout(), {});
  EXPECT_EQ(again.next_flight_id(), 2);
}

TEST(Recording, BadFilesAndFramesAreClearErrors) {
  EXPECT_THROW(RecordingReader("/nonexistent/run.db"), Error);
  const std::string text = fresh_path("text");
  std::ofstream(text) << "not a database at all, just some text\n";
  try {
    RecordingReader r(text);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not"), std::string::npos) << e.what();
  }
  // an SQLite file that is not a recording
  const std::string other = fresh_path("other");
  sqlite3* db = nullptr;
  sqlite3_open(other.c_str(), &db);
  sqlite3_exec(db, "CREATE TABLE t (x)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_THROW(RecordingReader{other}, Error);

  const std::string path = fresh_path("bad-frames");
  Recorder rec(path, tiny_layout(), {});
  rec.begin_segment({.flight_id = 1});
  const std::vector<float> short_x(7, 0.0f);
  EXPECT_THROW(rec.add_frame({.features = short_x}), Error);
  std::vector<float> nan_x(8, 0.0f);
  nan_x[6] = std::numeric_limits<float>::quiet_NaN();
  try {
    rec.add_frame({.features = nan_x});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b[0]"), std::string::npos) << e.what();
  }
  rec.rollback_segment();
  // reopening with another layout
  try {
    Recorder wrong(path, FeatureLayout::paper(), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("6099"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace forestpilot
