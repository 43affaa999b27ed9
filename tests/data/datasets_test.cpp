// Tests src/forestpilot/data/datasets.cpp.
#include "forestpilot/data/datasets.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../support/thread_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/rng.hpp"

namespace forestpilot {
namespace {

FeatureLayout small_layout() {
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
                 ("forestpilot_datasets_" + std::to_string(::getpid()) + "_" + name);
  for (const char* ext : {"", "-wal", "-shm"}) std::filesystem::remove(p.string() + ext);
  created_files().push_back(p.string());
  return p.string();
}

struct Row {
  std::vector<float> x;
  double y;
};

// `flights` flights of `frames` labelled frames from one noisy linear teacher
std::vector<std::vector<Row>> make_flights(int flights, int frames, std::uint64_t seed) {
  Rng rng(seed, "datasets-test");
  std::vector<std::vector<Row>> out(flights);
  for (auto& flight : out)
    for (int i = 0; i < frames; ++i) {
      Row r{std::vector<float>(8), 0.0};
      for (int k = 0; k < 8; ++k) r.x[k] = static_cast<float>(k + (k + 1) * rng.normal());
      r.y = 0.3 * r.x[0] - 0.1 * r.x[5] + 0.05 * rng.normal();
      flight.push_back(r);
    }
  return out;
}

void write_recording(const std::string& path, const FeatureLayout& layout,
                     const std::vector<std::vector<Row>>& flights, std::size_t first = 0,
                     std::size_t last = SIZE_MAX) {
  Recorder rec(path, layout, {});
  for (std::size_t f = first; f < std::min(last, flights.size()); ++f) {
    rec.begin_segment({.flight_id = static_cast<std::int64_t>(f + 1), .iteration = 1});
    for (std::size_t i = 0; i < flights[f].size(); ++i) {
      rec.add_frame({.frame_index = static_cast<std::int64_t>(i),
                     .features = flights[f][i].x,
                     .label = flights[f][i].y});
      // an unlabelled frame between labelled ones is skipped by training
      rec.add_frame(
          {.frame_index = static_cast<std::int64_t>(i) + 100000, .features = flights[f][i].x});
    }
    rec.commit_segment();
  }
}

std::string train_directly(const std::vector<std::vector<Row>>& a,
                           const std::vector<std::vector<Row>>& b) {
  std::vector<FlightInfo> info;
  for (const auto& f : a) info.push_back({"x", static_cast<std::int64_t>(f.size())});
  for (const auto& f : b) info.push_back({"x", static_cast<std::int64_t>(f.size())});
  RidgeTrainer trainer(small_layout(), info);
  int index = 0;
  for (const auto* set : {&a, &b})
    for (const auto& flight : *set) {
      for (const auto& r : flight) trainer.add(index, r.x, r.y);
      ++index;
    }
  auto result = trainer.finish();
  return nlohmann::json(result.model.weights.size()).dump() +
         result.model.to_json()["weights"].dump() + std::to_string(result.model.lambda);
}

TEST(Datasets, TrainingOnRecordingsEqualsFeedingTheTrainerDirectly) {
  const auto a = make_flights(4, 40, 1), b = make_flights(3, 50, 2);
  const std::string pa = fresh_path("a.db"), pb = fresh_path("b.db");
  write_recording(pa, small_layout(), a);
  write_recording(pb, small_layout(), b);
  const TrainingResult r = train_on_recordings({pa, pb}, {}, {});
  EXPECT_EQ(r.summary.samples, 4 * 40 + 3 * 50);
  EXPECT_EQ(r.summary.flights, 7);
  EXPECT_EQ(r.model.training.sources, (std::vector<std::string>{pa, pb}));
  EXPECT_EQ(r.model.training.iterations, (std::vector<int>{1}));
  EXPECT_EQ(nlohmann::json(r.model.weights.size()).dump() + r.model.to_json()["weights"].dump() +
                std::to_string(r.model.lambda),
            train_directly(a, b));
  EXPECT_NEAR(r.model.weights[0] / r.model.normalization.scale[0], 0.3, 0.02);
}

TEST(Datasets, ShardsOfARecordingTrainTheModelOfOneFileOnAnyNumberOfRanks) {
  const auto flights = make_flights(7, 30, 3);
  const std::string one = fresh_path("one.db"), sharded = fresh_path("s.db");
  write_recording(one, small_layout(), flights);
  // the ranks of a job of 2: flights 1-4 and 5-7
  const std::string shard0 = fresh_path("s.rank-0-of-2.db"),
                    shard1 = fresh_path("s.rank-1-of-2.db");
  write_recording(shard1, small_layout(), flights, 4, 7);
  write_recording(shard0, small_layout(), flights, 0, 4);
  EXPECT_EQ(recording_files(sharded), (std::vector<std::string>{shard0, shard1}));
  EXPECT_EQ(recording_files(one), (std::vector<std::string>{one}));
  auto weights = [](const TrainingResult& r) {
    return r.model.to_json()["weights"].dump() + " " + std::to_string(r.model.lambda);
  };
  const TrainingResult from_one = train_on_recordings({one}, {}, {});
  const TrainingResult from_shards = train_on_recordings({sharded}, {}, {});
  EXPECT_EQ(weights(from_shards), weights(from_one));
  EXPECT_EQ(from_shards.model.training.sources, (std::vector<std::string>{sharded}));
  for (int ranks = 2; ranks <= 3; ++ranks) {
    std::optional<TrainingResult> shared;
    testing::run_thread_team(ranks, [&](const Team& team) {
      auto r = train_on_recordings({sharded}, {}, {}, {}, team);
      if (team.leader()) shared = std::move(r);
    });
    ASSERT_TRUE(shared.has_value());
    EXPECT_EQ(weights(*shared), weights(from_one)) << ranks << " ranks";
  }
  // one reader on the name says what it is; a missing shard is named with its rank
  try {
    RecordingReader reader(sharded);
    FAIL() << "opened a sharded recording as one file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stored as 2 shards"), std::string::npos) << e.what();
  }
  std::filesystem::rename(shard1, shard1 + ".moved");
  try {
    train_on_recordings({sharded}, {}, {});
    FAIL() << "trained without a shard";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the part of rank 1 of 2 (" + shard1 + ") is missing"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::rename(shard1 + ".moved", shard1);
  // a shard of another job beside them
  const std::string stray = fresh_path("s.rank-2-of-3.db");
  write_recording(stray, small_layout(), flights, 0, 1);
  try {
    recording_files(sharded);
    FAIL() << "mixed shard sets accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("shards of jobs of 2 and 3 ranks"), std::string::npos)
        << e.what();
  }
  remove_recording(sharded);
  for (const auto& f : {shard0, shard1, stray}) EXPECT_FALSE(std::filesystem::exists(f)) << f;
}

TEST(Datasets, EvaluatesAPolicyOnRecordedFramesByPilot) {
  const std::string path = fresh_path("eval.db");
  const auto flights = make_flights(3, 20, 7);
  {
    Recorder rec(path, small_layout(), {});
    for (std::size_t f = 0; f < flights.size(); ++f) {
      rec.begin_segment({.flight_id = static_cast<std::int64_t>(f + 1),
                         .iteration = static_cast<int>(f + 1),
                         .pilot = f == 0 ? "expert" : "policy"});
      for (std::size_t i = 0; i < flights[f].size(); ++i)
        rec.add_frame({.frame_index = static_cast<std::int64_t>(i),
                       .features = flights[f][i].x,
                       .label = flights[f][i].y});
      rec.commit_segment();
    }
  }
  // a policy predicting u = x[0] (clipped to [-1, 1])
  LinearModel model{small_layout(), {}, Eigen::VectorXd::Zero(8), 0.0, 1.0, {}, {}};
  model.normalization.mean = Eigen::VectorXd::Zero(8);
  model.normalization.scale = Eigen::VectorXd::Ones(8);
  model.weights[0] = 1.0;
  const LinearPolicy policy(model);
  double sse = 0.0, sse_raw = 0.0;
  for (std::size_t f = 1; f < 3; ++f)
    for (const auto& r : flights[f]) {
      const double u = std::clamp(static_cast<double>(r.x[0]), -1.0, 1.0);
      sse += (u - r.y) * (u - r.y);
      sse_raw += (r.x[0] - r.y) * (r.x[0] - r.y);
    }
  const PolicyEvaluation e = evaluate_policy(policy, {path}, {.pilots = {"policy"}});
  EXPECT_EQ(e.samples, 40);
  EXPECT_EQ(e.flights, 2);
  EXPECT_NEAR(e.mse, sse / 40, 1e-12);
  EXPECT_NEAR(e.mse_unclipped, sse_raw / 40, 1e-9);
  EXPECT_GT(e.mse_unclipped, e.mse);  // clipping moved predictions towards the labels
  EXPECT_EQ(evaluate_policy(policy, {path}, {.iterations = {1}}).samples, 20);
  EXPECT_EQ(evaluate_policy(policy, {path}, {.pilots = {"o'brien"}}).samples, 0);
}

TEST(Datasets, AFramesPreviousFrameIsTheStepBeforeItInItsSegment) {
  const std::string path = fresh_path("previous");
  const std::vector<float> x(small_layout().dim(), 0.0f);
  {
    Recorder rec(path, small_layout(), {}, {.frames = FrameEncoding::png});
    for (int segment = 0; segment < 2; ++segment) {
      rec.begin_segment({.flight_id = 1, .iteration = 1});
      for (int i = 0; i < 3; ++i) {
        // the frame's grey level says its segment and step
        const cv::Mat image(4, 6, CV_8UC3, cv::Scalar::all(100 * segment + 10 * i));
        std::vector<unsigned char> bytes;
        encode_frame(image, rec.options(), bytes);
        // a control step every third camera frame, as a 30 Hz camera and a 10 Hz loop give
        rec.add_frame(
            {.frame_index = 9 * segment + 3 * i, .features = x, .label = 0.0, .image = bytes});
      }
      rec.commit_segment();
    }
  }
  const RecordingDataset data({path}, {});
  std::vector<std::pair<int, int>> seen;  // (frame's level, previous frame's level or -1)
  data.for_each_frame(
      [&](int, std::span<const float>, double, const cv::Mat& frame, const cv::Mat& previous) {
        seen.emplace_back(frame.at<cv::Vec3b>(0, 0)[0],
                          previous.empty() ? -1 : previous.at<cv::Vec3b>(0, 0)[0]);
      },
      true);
  EXPECT_EQ(seen, (std::vector<std::pair<int, int>>{
                      {0, -1}, {10, 0}, {20, 10}, {100, -1}, {110, 100}, {120, 110}}));
  int without = 0;
  data.for_each_frame([&](int, std::span<const float>, double, const cv::Mat&,
                          const cv::Mat& previous) { without += previous.empty(); },
                      false);
  EXPECT_EQ(without, 6);  // not asked for: none decoded
}

TEST(Datasets, BadRecordingsAreClearErrors) {
  const std::string pa = fresh_path("la.db"), pb = fresh_path("lb.db");
  write_recording(pa, small_layout(), make_flights(2, 10, 3));
  Recorder(pb, FeatureLayout(3, 1, {{"a", 3, true}, {"b", 2, false}}), {});
  try {
    train_on_recordings({pa, pb}, {}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(pb), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("layout"), std::string::npos) << e.what();
  }
  EXPECT_THROW(train_on_recordings({fresh_path("missing.db")}, {}, {}), Error);
  // only iteration 1 exists: asking for iteration 3 leaves nothing to train on
  EXPECT_THROW(train_on_recordings({pa}, {.iterations = {3}}, {}), Error);
}

void write_csv(const std::string& path, const std::vector<std::vector<Row>>& flights,
               bool flight_column, const std::string& bad_cell = "") {
  const FeatureLayout layout = small_layout();
  std::ofstream out(path);
  for (int i = 0; i < layout.dim(); ++i) out << layout.feature_name(i) << ",";
  out << (flight_column ? "flight," : "") << "label\n";
  for (std::size_t f = 0; f < flights.size(); ++f)
    for (const auto& r : flights[f]) {
      for (int i = 0; i < layout.dim(); ++i)
        out << (i == 2 && !bad_cell.empty() ? bad_cell : std::to_string(r.x[i])) << ",";
      if (flight_column) out << "run" << f << ",";
      out << r.y << "\n";
    }
}

TEST(Datasets, TrainsFromCsvWithFlights) {
  const auto flights = make_flights(6, 30, 4);
  const std::string path = fresh_path("train.csv");
  write_csv(path, flights, true);
  const CsvDataset csv(path);
  EXPECT_TRUE(csv.has_flight_column());
  const TrainingResult r = csv.train(small_layout(), {});
  EXPECT_EQ(r.summary.samples, 180);
  EXPECT_EQ(r.summary.flights, 6);
  EXPECT_EQ(r.summary.heldout_flights, 1);
  EXPECT_NEAR(r.model.weights[0] / r.model.normalization.scale[0], 0.3, 0.02);
}

TEST(Datasets, CsvWithoutFlightsIsOneFlight) {
  const std::string path = fresh_path("one.csv");
  write_csv(path, make_flights(2, 50, 5), false);
  const TrainingResult r = CsvDataset(path).train(small_layout(), {});
  EXPECT_EQ(r.summary.flights, 1);
  EXPECT_NE(r.summary.split_rule.find("one flight"), std::string::npos);
}

TEST(Datasets, BadCsvIsAClearError) {
  const std::string nan_path = fresh_path("nan.csv");
  write_csv(nan_path, make_flights(2, 5, 6), true, "nan");
  try {
    CsvDataset(nan_path).train(small_layout(), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("a[2]"), std::string::npos) << e.what();
  }
  const std::string text_path = fresh_path("text.csv");
  write_csv(text_path, make_flights(2, 5, 6), true, "abc");
  EXPECT_THROW(CsvDataset(text_path).train(small_layout(), {}), Error);
  // a layout other than the header's
  const std::string ok = fresh_path("ok.csv");
  write_csv(ok, make_flights(2, 5, 6), true);
  EXPECT_THROW(CsvDataset(ok).train(FeatureLayout::paper(), {}), Error);
  EXPECT_THROW(CsvDataset(fresh_path("missing.csv")), Error);
  const std::string empty = fresh_path("empty.csv");
  { std::ofstream(empty) << "a[0],label\n"; }
  EXPECT_THROW(CsvDataset(empty).train(FeatureLayout(1, 1, {{"a", 1, true}}), {}), Error);
}

TEST(Datasets, PaperLayoutFromTheHeaderGroups) {
  const std::string path = fresh_path("paper.csv");
  const FeatureLayout want = FeatureLayout::paper(3, 2, {.flow = false, .drift = false});
  {
    std::ofstream out(path);
    for (int i = 0; i < want.dim(); ++i) out << want.feature_name(i) << ",";
    out << "label\n";
  }
  EXPECT_EQ(CsvDataset(path).paper_layout(3, 2), want);
}

}  // namespace
}  // namespace forestpilot
