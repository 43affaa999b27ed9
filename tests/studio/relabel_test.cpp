// Tests src/forestpilot/studio/relabel.cpp: frames in flight order, labels written by source and
// labeller, skipped frames left unlabelled, bad batches refused whole.
#include "forestpilot/studio/relabel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "../dagger/test_worlds.hpp"
#include "forestpilot/core/error.hpp"
#include "studio_fixtures.hpp"

namespace forestpilot::studio {
namespace {

using testing::TempDir;

// label of frame (segment, index) of `source` as the learner reads it (NaN: none)
std::vector<double> labels_of(const std::string& path, const std::string& source) {
  SampleFilter f;
  f.label_source = source;
  f.require_label = false;
  std::vector<double> out;
  RecordingReader(path).for_each_sample(f, [&](const Sample& s) { out.push_back(s.label); });
  return out;
}

TEST(RelabelRecording, ListsFramesInFlightOrderWithTheirImages) {
  TempDir dir("relabel_list");
  const std::string db = dir.path("flight.db");
  testing::write_studio_recording(db, 2, 15);
  RelabelRecording r(db, "human", "alice");
  EXPECT_EQ(r.frames(), 30);
  EXPECT_EQ(r.labelled(), 0);
  EXPECT_EQ(r.name(), "flight.db");
  EXPECT_DOUBLE_EQ(r.control_period_s(), 0.1);
  EXPECT_EQ(r.width(), 64);
  const auto views = r.views();
  ASSERT_EQ(views.size(), 30u);
  EXPECT_EQ(views[14].key.frame_index, 14);
  EXPECT_EQ(views[15].key.frame_index, 0);
  EXPECT_LT(views[14].key.segment_id, views[15].key.segment_id);
  EXPECT_TRUE(views[3].has_image);
  ASSERT_TRUE(views[3].policy_command.has_value());
  EXPECT_DOUBLE_EQ(*views[3].policy_command, -0.5);
  const EncodedImage image = r.image(3);
  EXPECT_EQ(image.encoding, "jpeg");
  ASSERT_GT(image.data.size(), 2u);
  EXPECT_EQ(image.data[0], 0xFF);  // JPEG's SOI marker
  EXPECT_EQ(image.data[1], 0xD8);
  EXPECT_THROW(r.image(30), Error);
}

TEST(RelabelRecording, WritesLabelsOfItsSourceAndLeavesSkippedFramesUnlabelled) {
  TempDir dir("relabel_write");
  const std::string db = dir.path("flight.db");
  testing::write_studio_recording(db, 1, 10);
  {
    RelabelRecording r(db, "human", "alice");
    const std::vector<std::pair<std::int64_t, double>> labels{{0, 0.5}, {1, -0.25}, {4, 1.0}};
    EXPECT_EQ(r.write(labels), 3);
    // a frame labelled again keeps one label, the last
    EXPECT_EQ(r.write(std::vector<std::pair<std::int64_t, double>>{{1, 0.75}}), 3);
  }
  const auto human = labels_of(db, "human");
  ASSERT_EQ(human.size(), 10u);
  EXPECT_DOUBLE_EQ(human[0], 0.5);
  EXPECT_DOUBLE_EQ(human[1], 0.75);
  EXPECT_TRUE(std::isnan(human[2]));  // skipped: no label, not 0
  EXPECT_DOUBLE_EQ(human[4], 1.0);
  EXPECT_EQ(RecordingReader(db).label_coverage("human").labelled, 3);
  EXPECT_EQ(RecordingReader(db).label_coverage("expert").labelled, 0);
  // reopened, the labels are there (the page resumes after the last one)
  RelabelRecording again(db, "human", "bob");
  EXPECT_EQ(again.labelled(), 3);
  ASSERT_TRUE(again.views()[4].label.has_value());
  EXPECT_DOUBLE_EQ(*again.views()[4].label, 1.0);
  EXPECT_FALSE(again.views()[5].label.has_value());
}

TEST(RelabelRecording, RefusesABadBatchWholeAndNamesTheFrame) {
  TempDir dir("relabel_bad");
  const std::string db = dir.path("flight.db");
  testing::write_studio_recording(db, 1, 10);
  RelabelRecording r(db, "human", "alice");
  for (const auto& bad : std::vector<std::pair<std::int64_t, double>>{
           {10, 0.0}, {-1, 0.0}, {3, 1.5}, {3, std::nan("")}}) {
    const std::vector<std::pair<std::int64_t, double>> batch{{0, 0.1}, bad};
    try {
      r.write(batch);
      ADD_FAILURE() << "accepted frame " << bad.first << " = " << bad.second;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("frame " + std::to_string(bad.first)), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(r.labelled(), 0);
  EXPECT_EQ(RecordingReader(db).label_coverage("human").labelled, 0);
}

TEST(RelabelRecording, RefusesMissingAndEmptyRecordings) {
  TempDir dir("relabel_missing");
  try {
    RelabelRecording r(dir.path("nothing.db"), "human", "alice");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nothing.db: no such recording"), std::string::npos);
  }
  const std::string empty = dir.path("empty.db");
  { Recorder rec(empty, testing::studio_layout(), {}); }
  EXPECT_THROW(RelabelRecording(empty, "human", "alice"), Error);
  const std::string blind = dir.path("no-images.db");
  testing::write_studio_recording(blind, 1, 5, /*images=*/false);
  try {
    RelabelRecording r(blind, "human", "alice");
    ADD_FAILURE() << "a recording without camera frames was opened for relabelling";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--frames jpeg"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace forestpilot::studio
