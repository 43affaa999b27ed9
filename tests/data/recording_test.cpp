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
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <optional>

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

// the first column of every row of `sql` on `path`, read with sqlite3 directly
std::vector<std::optional<double>> query_doubles(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
  std::vector<std::optional<double>> out;
  while (sqlite3_step(s) == SQLITE_ROW)
    for (int c = 0; c < sqlite3_column_count(s); ++c)
      out.push_back(sqlite3_column_type(s, c) == SQLITE_NULL
                        ? std::nullopt
                        : std::optional<double>(sqlite3_column_double(s, c)));
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

std::vector<std::string> query_text(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
  std::vector<std::string> out;
  while (sqlite3_step(s) == SQLITE_ROW) {
    const auto* t = sqlite3_column_text(s, 0);
    out.emplace_back(t ? reinterpret_cast<const char*>(t) : "");
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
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
    if (i % 4 != 3) f.label = 0.01 * static_cast<double>(i);  // every 4th unlabelled
    f.policy_command = iteration > 1 ? std::optional<double>(-0.25) : std::nullopt;
    f.intervention = i == 5;
    f.state = VehicleStateRecord{1.0 * static_cast<double>(i), -0.5, 0.1, 0.2, 0.01};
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
  EXPECT_FALSE(reader.run().camera.has_value());
  EXPECT_EQ(reader.schema_version(), 2);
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
    EXPECT_EQ(s.segment_id, segments[expected_index < 10 ? 0 : 1].segment_id);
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

TEST(Recording, SamplesCarryTimePosePolicyAndCollisionAndASegmentReadsAlone) {
  const std::string path = fresh_path("sample_fields");
  {
    Recorder rec(path, tiny_layout(), {.world = "forest", .seed = 1});
    record_segment(rec, 1, 1, 0, 10);
    record_segment(rec, 2, 2, 0, 8);
  }
  const RecordingReader reader(path);
  const auto segments = reader.segments();
  ASSERT_EQ(segments.size(), 2u);
  std::int64_t seen = 0;
  SampleFilter second{.segments = {segments[1].segment_id}, .require_label = false};
  reader.for_each_sample(second, [&](const Sample& s) {
    EXPECT_EQ(s.segment_id, segments[1].segment_id);
    EXPECT_DOUBLE_EQ(s.time_s, 0.1 * static_cast<double>(s.frame_index));
    ASSERT_TRUE(s.policy_command.has_value());  // iteration 2: a policy flew
    EXPECT_EQ(*s.policy_command, -0.25);
    ASSERT_TRUE(s.state.has_value());
    EXPECT_EQ(s.state->x_m, static_cast<double>(s.frame_index));
    EXPECT_EQ(s.state->y_m, -0.5);
    EXPECT_EQ(s.state->yaw_rad, 0.1);
    EXPECT_EQ(s.collision.has_value(), s.frame_index == 6);
    if (s.collision) {
      EXPECT_EQ(s.collision->obstacle_id, 42);
      EXPECT_EQ(s.collision->kind, "trunk");
    }
    ++seen;
  });
  EXPECT_EQ(seen, 8);
  reader.for_each_sample({.segments = {segments[0].segment_id}, .require_label = false},
                         [](const Sample& s) { EXPECT_FALSE(s.policy_command.has_value()); });
  EXPECT_EQ(reader.for_each_sample({.segments = {12345}}, [](const Sample&) {}), 0);
}

// a smooth colour gradient with one odd pixel: PNG keeps it exactly, JPEG nearly
cv::Mat test_image(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      image.at<cv::Vec3b>(r, c) = {static_cast<unsigned char>(2 * c),
                                   static_cast<unsigned char>(3 * r),
                                   static_cast<unsigned char>(100 + c - r)};
  image.at<cv::Vec3b>(3, 4) = {1, 2, 3};
  return image;
}

// one segment of frames 0..count-1, frame 0 with `image`
SegmentSummary record_images(Recorder& rec, const cv::Mat& image, int count) {
  rec.begin_segment({.flight_id = rec.next_flight_id(), .iteration = 1, .pilot = "expert"});
  const std::vector<float> x(8, 0.5f);
  std::vector<unsigned char> bytes;
  encode_frame(image, rec.options(), bytes);
  for (int i = 0; i < count; ++i)
    rec.add_frame({.frame_index = i,
                   .features = x,
                   .image = i == 0 ? std::span<const unsigned char>(bytes)
                                   : std::span<const unsigned char>()});
  return rec.commit_segment();
}

TEST(Recording, ImagesRoundTripExactlyAsPngAndCloselyAsJpeg) {
  const cv::Mat image = test_image(64, 48);
  // png: exact
  const std::string png = fresh_path("png");
  {
    Recorder rec(png, tiny_layout(), {}, {.frames = FrameEncoding::png});
    record_images(rec, image, 2);
  }
  const RecordingReader png_reader(png);
  const std::int64_t png_segment = png_reader.segments()[0].segment_id;
  const cv::Mat back = png_reader.frame_image(png_segment, 0);
  ASSERT_EQ(back.type(), CV_8UC3);
  ASSERT_EQ(back.size(), image.size());
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
  EXPECT_TRUE(png_reader.frame_image(png_segment, 1).empty());   // a frame without image
  EXPECT_TRUE(png_reader.frame_image(png_segment, 99).empty());  // no such frame

  // jpeg: close, and stored with its encoding's name
  const std::string jpeg = fresh_path("jpeg");
  {
    Recorder rec(jpeg, tiny_layout(), {}, {.frames = FrameEncoding::jpeg, .jpeg_quality = 95});
    record_images(rec, image, 1);
  }
  const RecordingReader jpeg_reader(jpeg);
  const cv::Mat lossy = jpeg_reader.frame_image(jpeg_reader.segments()[0].segment_id, 0);
  ASSERT_EQ(lossy.type(), CV_8UC3);
  ASSERT_EQ(lossy.size(), image.size());
  const double mean_error = cv::norm(lossy, image, cv::NORM_L1) / (64.0 * 48.0 * 3.0);
  EXPECT_GT(mean_error, 0.0);  // it is lossy
  EXPECT_LT(mean_error, 3.0);  // mean error in 8-bit levels
  EXPECT_EQ(query_text(jpeg, "SELECT encoding FROM frame_images"),
            (std::vector<std::string>{"jpeg"}));
  EXPECT_EQ(query_text(png, "SELECT encoding FROM frame_images"),
            (std::vector<std::string>{"png"}));

  // none: encode_frame gives nothing; an image passed anyway, or in another encoding, is an error
  const std::string none = fresh_path("no-images");
  Recorder rec(none, tiny_layout(), {});
  std::vector<unsigned char> bytes = {1, 2, 3};
  encode_frame(image, rec.options(), bytes);
  EXPECT_TRUE(bytes.empty());
  encode_frame(image, {.frames = FrameEncoding::png}, bytes);
  rec.begin_segment({.flight_id = 1});
  const std::vector<float> x(8, 0.5f);
  EXPECT_THROW(rec.add_frame({.features = x, .image = bytes}), Error);
  rec.rollback_segment();
  Recorder jpeg_rec(fresh_path("jpeg-png"), tiny_layout(), {}, {.frames = FrameEncoding::jpeg});
  jpeg_rec.begin_segment({.flight_id = 1});
  try {
    jpeg_rec.add_frame({.features = x, .image = bytes});  // PNG bytes to a JPEG recorder
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not jpeg"), std::string::npos) << e.what();
  }
  jpeg_rec.rollback_segment();
  // a 16-bit frame is not a camera frame
  EXPECT_THROW(encode_frame(cv::Mat(4, 4, CV_16UC3), {.frames = FrameEncoding::png}, bytes), Error);
}

TEST(Recording, FrameEncodingAndOptionsNameTheirChoices) {
  EXPECT_EQ(parse_frame_encoding("none"), FrameEncoding::none);
  EXPECT_EQ(parse_frame_encoding("png"), FrameEncoding::png);
  EXPECT_EQ(parse_frame_encoding("jpeg"), FrameEncoding::jpeg);
  for (auto e : {FrameEncoding::none, FrameEncoding::png, FrameEncoding::jpeg})
    EXPECT_EQ(parse_frame_encoding(to_string(e)), e);
  try {
    parse_frame_encoding("gif", "--frames");
    FAIL();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("--frames"), std::string::npos) << m;
    EXPECT_NE(m.find("'gif'"), std::string::npos) << m;
    EXPECT_NE(m.find("none, png or jpeg"), std::string::npos) << m;
  }
  EXPECT_TRUE(RecorderOptions{}.is_valid());
  EXPECT_EQ((RecorderOptions{.jpeg_quality = 101}.is_valid().message()),
            "jpeg_quality must be in 0..100 (got 101)");
  EXPECT_EQ((RecorderOptions{.png_compression = -1}.is_valid().message()),
            "png_compression must be in 0..9 (got -1)");
  EXPECT_THROW(Recorder(fresh_path("bad-options"), tiny_layout(), {}, {.jpeg_quality = 101}),
               Error);
}

TEST(Recording, FramesWithAndWithoutGroundTruth) {
  const std::string path = fresh_path("ground-truth");
  {
    Recorder rec(path, tiny_layout(), {});
    rec.begin_segment({.flight_id = 1, .iteration = 1, .pilot = "human"});
    const std::vector<float> x(8, 0.25f);
    rec.add_frame(
        {.frame_index = 0, .features = x, .state = VehicleStateRecord{1.5, -2.0, 0.3, 0.4, -0.05}});
    rec.add_frame({.frame_index = 1, .features = x});  // a real drone: no ground truth
    rec.commit_segment();
  }
  const auto rows = query_doubles(
      path,
      "SELECT x_m, y_m, yaw_rad, lateral_velocity_mps, roll_rad FROM frames ORDER BY frame_index");
  ASSERT_EQ(rows.size(), 10u);
  const std::vector<std::optional<double>> with = {1.5, -2.0, 0.3, 0.4, -0.05};
  EXPECT_EQ(std::vector<std::optional<double>>(rows.begin(), rows.begin() + 5), with);
  for (std::size_t i = 5; i < 10; ++i) EXPECT_FALSE(rows[i].has_value()) << i;
  // both frames are samples all the same
  const RecordingReader reader(path);
  EXPECT_EQ(reader.for_each_sample({.require_label = false}, [](const Sample&) {}), 2);
}

TEST(Recording, CameraRoundTripsInMeta) {
  const CameraSpec camera{640, 360, 30.0, 93.0};
  const std::string path = fresh_path("camera");
  { Recorder rec(path, tiny_layout(), {.world = "dense", .seed = 3, .camera = camera}); }
  {
    const RecordingReader reader(path);
    const RunInfo run = reader.run();
    ASSERT_TRUE(run.camera.has_value());
    EXPECT_EQ(run.camera->width, 640);
    EXPECT_EQ(run.camera->height, 360);
    EXPECT_EQ(run.camera->rate_hz, 30.0);
    EXPECT_EQ(run.camera->hfov_deg, 93.0);
    EXPECT_EQ(run.world, "dense");
  }
  // appending: with the same camera or an unknown one, yes; with another camera, no
  { Recorder same(path, tiny_layout(), {.camera = camera}); }
  { Recorder unknown(path, tiny_layout(), {}); }
  try {
    Recorder other(path, tiny_layout(), {.camera = CameraSpec{320, 240, 30.0, 93.0}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Recorder(fresh_path("bad-camera"), tiny_layout(), {.camera = CameraSpec{}}), Error);
  // no camera: none in meta
  const std::string without = fresh_path("no-camera");
  { Recorder rec(without, tiny_layout(), {}); }
  EXPECT_FALSE(RecordingReader(without).run().camera.has_value());
  EXPECT_TRUE(query_text(without, "SELECT value FROM meta WHERE key = 'camera'").empty());
  EXPECT_EQ(RecordingReader(without).schema_version(), kRecordingSchemaVersion);
}

TEST(Recording, LabelsOfTwoSourcesOnTheSameFrameReadBackPerSource) {
  const std::string path = fresh_path("two-sources");
  std::int64_t segment = 0;
  {
    Recorder rec(path, tiny_layout(), {});
    record_segment(rec, 1, 1, 0, 8);  // expert labels on frames 0, 1, 2, 4, 5, 6
    segment = RecordingReader(path).segments()[0].segment_id;
    const std::vector<LabelRecord> human = {{{segment, 0}, -0.5}, {{segment, 3}, 0.75}};
    EXPECT_EQ(rec.write_labels("human", "alice", human), 2);
    // a segment flown and labelled by a person directly
    rec.begin_segment({.flight_id = 2,
                       .iteration = 2,
                       .pilot = "policy-1",
                       .label_source = "human",
                       .labeller = "bob"});
    const std::vector<float> x(8, 0.5f);
    rec.add_frame({.frame_index = 0, .features = x, .label = 0.125});
    rec.add_frame({.frame_index = 1, .features = x});
    rec.commit_segment();
  }
  const RecordingReader reader(path);
  EXPECT_EQ(reader.label_sources(), (std::vector<std::string>{"expert", "human"}));
  // frame 0 of flight 1 has both, each read back by its source
  std::map<std::int64_t, double> expert;
  reader.for_each_sample({.iterations = {1}}, [&](const Sample& s) {
    EXPECT_EQ(s.segment_id, segment);
    expert[s.frame_index] = s.label;
  });
  std::map<std::int64_t, double> recorded;
  for (std::int64_t i : {0, 1, 2, 4, 5, 6}) recorded[i] = 0.01 * static_cast<double>(i);
  EXPECT_EQ(expert, recorded);
  std::map<std::int64_t, double> human;
  reader.for_each_sample({.iterations = {1}, .label_source = "human"},
                         [&](const Sample& s) { human[s.frame_index] = s.label; });
  EXPECT_EQ(human, (std::map<std::int64_t, double>{{0, -0.5}, {3, 0.75}}));
  EXPECT_EQ(reader.for_each_sample({.iterations = {2}, .label_source = "human"},
                                   [](const Sample& s) { EXPECT_EQ(s.label, 0.125); }),
            1);
  EXPECT_EQ(reader.for_each_sample({.iterations = {2}}, [](const Sample&) {}), 0);  // no expert
  EXPECT_EQ(reader.for_each_sample({.label_source = "nobody"}, [](const Sample&) {}), 0);
  // who gave them
  EXPECT_EQ(query_text(path,
                       "SELECT DISTINCT labeller FROM labels WHERE source = 'human' "
                       "ORDER BY labeller"),
            (std::vector<std::string>{"alice", "bob"}));
  EXPECT_EQ(query_text(path, "SELECT DISTINCT labeller FROM labels WHERE source = 'expert'"),
            (std::vector<std::string>{""}));
  // coverage by source and iteration
  const auto all_human = reader.label_coverage("human");
  EXPECT_EQ(all_human.frames, 10);
  EXPECT_EQ(all_human.labelled, 3);
  const auto first_expert = reader.label_coverage("expert", {1});
  EXPECT_EQ(first_expert.frames, 8);
  EXPECT_EQ(first_expert.labelled, 6);
  EXPECT_EQ(reader.label_coverage("expert", {7}).frames, 0);
}

TEST(Recording, LabelsWrittenTheNextDayTrainOnlyTheLabelledFrames) {
  const std::string path = fresh_path("relabel");
  {
    Recorder rec(path, tiny_layout(), {.world = "forest", .seed = 5});
    record_segment(rec, 1, 1, 0, 10);
    record_segment(rec, 2, 2, 0, 10);
  }
  // the next day: the file is reopened and a person labels frames 2, 5 of flight 1, 7 of flight 2
  std::int64_t first = 0, second = 0;
  {
    const RecordingReader reader(path);
    EXPECT_EQ(reader.for_each_sample({.label_source = "human"}, [](const Sample&) {}), 0);
    first = reader.segments()[0].segment_id;
    second = reader.segments()[1].segment_id;
  }
  {
    Recorder rec(path, tiny_layout(), {});
    const std::vector<LabelRecord> labels = {
        {{first, 2}, 0.2}, {{first, 5}, -0.9}, {{second, 7}, 0.0}, {{first, 9}, 0.3}};
    EXPECT_EQ(rec.write_labels("human", "carol", labels), 4);
    // relabelling a frame replaces its label of that source
    const std::vector<LabelRecord> again = {{{first, 9}, 0.35}};
    EXPECT_EQ(rec.write_labels("human", "carol", again), 1);
    EXPECT_EQ(rec.write_labels("human", "carol", {}), 0);
  }
  const RecordingReader reader(path);
  // training on "human": only the labelled frames, with their labels
  std::vector<std::pair<std::int64_t, std::int64_t>> seen;
  std::vector<double> values;
  const std::int64_t n = reader.for_each_sample({.label_source = "human"}, [&](const Sample& s) {
    seen.emplace_back(s.flight_id, s.frame_index);
    values.push_back(s.label);
    const auto x = features_of(s.flight_id, s.frame_index);
    EXPECT_TRUE(std::equal(x.begin(), x.end(), s.features.begin()));
  });
  EXPECT_EQ(n, 4);
  EXPECT_EQ(seen,
            (std::vector<std::pair<std::int64_t, std::int64_t>>{{1, 2}, {1, 5}, {1, 9}, {2, 7}}));
  EXPECT_EQ(values, (std::vector<double>{0.2, -0.9, 0.35, 0.0}));
  const auto flights = reader.flights({.label_source = "human"});
  ASSERT_EQ(flights.size(), 2u);
  EXPECT_EQ(flights[0].samples, 3);
  EXPECT_EQ(flights[1].samples, 1);
  EXPECT_EQ(flights[1].frames, 10);
  // the other frames stay unlabelled: NaN, never 0
  int unlabelled = 0;
  reader.for_each_sample({.label_source = "human", .require_label = false}, [&](const Sample& s) {
    const bool labelled =
        (s.flight_id == 1 && (s.frame_index == 2 || s.frame_index == 5 || s.frame_index == 9)) ||
        (s.flight_id == 2 && s.frame_index == 7);
    if (!labelled) {
      EXPECT_TRUE(std::isnan(s.label)) << s.flight_id << " " << s.frame_index;
      ++unlabelled;
    }
  });
  EXPECT_EQ(unlabelled, 16);
  const auto coverage = reader.label_coverage("human");
  EXPECT_EQ(coverage.frames, 20);
  EXPECT_EQ(coverage.labelled, 4);
  // the expert's labels are untouched
  EXPECT_EQ(reader.for_each_sample({}, [](const Sample&) {}), 2 * 8);  // frames 3, 7 have none
  EXPECT_EQ(reader.label_coverage("expert").labelled, 16);
}

TEST(Recording, WriteLabelsRefusesBadLabelsAndWritesNoneOfThem) {
  const std::string path = fresh_path("bad-labels");
  Recorder rec(path, tiny_layout(), {});
  record_segment(rec, 1, 1, 0, 5);
  const std::int64_t segment = RecordingReader(path).segments()[0].segment_id;
  const auto message = [&](const std::string& source, const std::vector<LabelRecord>& labels) {
    try {
      rec.write_labels(source, "dave", labels);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // a frame that does not exist, after a good label: neither is written
  std::string m = message("human", {{{segment, 1}, 0.5}, {{segment, 17}, 0.5}});
  EXPECT_NE(m.find("'human'"), std::string::npos) << m;
  EXPECT_NE(m.find("segment " + std::to_string(segment) + " frame 17"), std::string::npos) << m;
  EXPECT_NE(m.find("no such frame"), std::string::npos) << m;
  m = message("human", {{{segment + 40, 0}, 0.5}});
  EXPECT_NE(m.find("segment " + std::to_string(segment + 40) + " frame 0"), std::string::npos) << m;
  // non-finite values
  m = message("human", {{{segment, 2}, std::numeric_limits<double>::quiet_NaN()}});
  EXPECT_NE(m.find("segment " + std::to_string(segment) + " frame 2"), std::string::npos) << m;
  EXPECT_NE(m.find("not finite"), std::string::npos) << m;
  m = message("human", {{{segment, 2}, std::numeric_limits<double>::infinity()}});
  EXPECT_NE(m.find("not finite"), std::string::npos) << m;
  // an empty source
  m = message("", {{{segment, 2}, 0.5}});
  EXPECT_NE(m.find("empty source"), std::string::npos) << m;
  // a segment open at the time
  rec.begin_segment({.flight_id = 2});
  m = message("human", {{{segment, 2}, 0.5}});
  EXPECT_NE(m.find("open"), std::string::npos) << m;
  rec.rollback_segment();
  EXPECT_EQ(RecordingReader(path).label_coverage("human").labelled, 0);
  EXPECT_EQ(query_text(path, "SELECT COUNT(*) FROM labels WHERE source = 'human'"),
            (std::vector<std::string>{"0"}));
  // and the recorder still works
  EXPECT_EQ(rec.write_labels("human", "dave", std::vector<LabelRecord>{{{segment, 1}, 0.5}}), 1);
  EXPECT_EQ(RecordingReader(path).label_coverage("human").labelled, 1);
  // labels recorded with the frames: a non-finite one and an empty source are errors too
  rec.begin_segment({.flight_id = 3});
  const std::vector<float> x(8, 0.5f);
  EXPECT_THROW(rec.add_frame({.features = x, .label = std::numeric_limits<double>::quiet_NaN()}),
               Error);
  rec.rollback_segment();
  EXPECT_THROW(rec.begin_segment({.flight_id = 3, .label_source = ""}), Error);
  EXPECT_FALSE(rec.segment_open());
}

std::string fixture_path() {
  return std::string(FORESTPILOT_TEST_DATA_DIR) + "/fixtures/recording-v1.db";
}

TEST(RecordingV1, TheFixtureReadsAsSourceExpert) {
  const std::string path = fixture_path();
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  const RecordingReader reader(path);
  EXPECT_EQ(reader.schema_version(), 1);
  EXPECT_EQ(reader.layout().dim(), 705);
  EXPECT_EQ(reader.layout().grid_x(), 4);
  EXPECT_EQ(reader.layout().grid_y(), 3);
  const RunInfo run = reader.run();
  EXPECT_EQ(run.world, "park");
  EXPECT_EQ(run.seed, 1u);
  EXPECT_FALSE(run.camera.has_value());
  EXPECT_EQ(reader.label_sources(), (std::vector<std::string>{"expert"}));
  const auto segments = reader.segments();
  ASSERT_EQ(segments.size(), 1u);
  EXPECT_EQ(segments[0].pilot, "flow-balance");

  // 42 labelled samples of source "expert", labels as the file's expert_label column says
  const auto stored =
      query_doubles(path,
                    "SELECT f.expert_label FROM frames f JOIN segments s USING (segment_id) "
                    "ORDER BY s.flight_id, s.segment_index, f.frame_index");
  ASSERT_EQ(stored.size(), 42u);
  std::vector<std::optional<double>> labels;
  const std::int64_t n = reader.for_each_sample({}, [&](const Sample& s) {
    EXPECT_EQ(s.features.size(), 705u);
    EXPECT_EQ(s.segment_id, segments[0].segment_id);
    labels.emplace_back(s.label);
  });
  EXPECT_EQ(n, 42);
  EXPECT_EQ(labels, stored);
  const auto flights = reader.flights();
  ASSERT_EQ(flights.size(), 1u);
  EXPECT_EQ(flights[0].samples, 42);
  // no other source: no labelled sample, every label NaN
  EXPECT_EQ(reader.for_each_sample({.label_source = "human"}, [](const Sample&) {}), 0);
  EXPECT_TRUE(reader.flights({.label_source = "human"}).empty());
  EXPECT_EQ(reader.for_each_sample({.label_source = "human", .require_label = false},
                                   [](const Sample& s) { EXPECT_TRUE(std::isnan(s.label)); }),
            42);

  // coverage
  const auto expert = reader.label_coverage("expert");
  EXPECT_EQ(expert.frames, 42);
  EXPECT_EQ(expert.labelled, 42);
  const auto human = reader.label_coverage("human");
  EXPECT_EQ(human.frames, 42);
  EXPECT_EQ(human.labelled, 0);
  EXPECT_EQ(reader.label_coverage("expert", {segments[0].iteration + 1}).frames, 0);

  // its two PNG frames decode to 320x240 BGR
  for (int frame : {0, 1}) {
    const cv::Mat image = reader.frame_image(segments[0].segment_id, frame);
    EXPECT_EQ(image.cols, 320) << frame;
    EXPECT_EQ(image.rows, 240) << frame;
    EXPECT_EQ(image.type(), CV_8UC3) << frame;
  }
  EXPECT_TRUE(reader.frame_image(segments[0].segment_id, 2).empty());
}

TEST(RecordingV1, RecorderRefusesToAppendToIt) {
  const std::string copy = fresh_path("v1-copy");
  std::filesystem::copy_file(fixture_path(), copy);
  const auto bytes = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary | std::ios::ate);
    std::string out(static_cast<std::size_t>(in.tellg()), '\0');
    in.seekg(0);
    in.read(out.data(), static_cast<std::streamsize>(out.size()));
    return out;
  };
  const std::string before = bytes(copy);
  const FeatureLayout layout = RecordingReader(copy).layout();
  try {
    Recorder rec(copy, layout, {});
    FAIL() << "appended to a version-1 recording";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(copy), std::string::npos) << m;
    EXPECT_NE(m.find("read-only"), std::string::npos) << m;
    EXPECT_NE(m.find("version 1"), std::string::npos) << m;
  }
  EXPECT_EQ(bytes(copy), before) << "the refused file was modified";
  EXPECT_EQ(RecordingReader(copy).for_each_sample({}, [](const Sample&) {}), 42);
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
  // nor is it one to record into
  try {
    Recorder rec(other, tiny_layout(), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a forestpilot recording"), std::string::npos)
        << e.what();
  }
  try {
    Recorder rec(text, tiny_layout(), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not an SQLite database"), std::string::npos) << e.what();
  }
  // a recording of a newer schema
  const std::string newer = fresh_path("newer");
  { Recorder rec(newer, tiny_layout(), {}); }
  sqlite3_open(newer.c_str(), &db);
  sqlite3_exec(db, "UPDATE meta SET value = '3' WHERE key = 'schema_version'", nullptr, nullptr,
               nullptr);
  sqlite3_close(db);
  for (int recorder = 0; recorder < 2; ++recorder) {
    try {
      if (recorder)
        Recorder rec(newer, tiny_layout(), {});
      else
        RecordingReader r(newer);
      FAIL();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("schema version 3 is not supported"), std::string::npos)
          << e.what();
    }
  }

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
