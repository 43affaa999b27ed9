// Tests src/forestpilot/vision/layout.cpp.
#include "forestpilot/vision/layout.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

TEST(FeatureLayout, PaperLayoutHas6099ValuesWithDocumentedOffsets) {
  const auto layout = FeatureLayout::paper();
  EXPECT_EQ(layout.dim(), 6099);
  EXPECT_EQ(layout.window_stride(), 58);
  EXPECT_EQ(layout.visual_dim(), 6090);
  const int radon = layout.find_group("radon");
  const int st = layout.find_group("structure_tensor");
  const int laws = layout.find_group("laws");
  const int flow = layout.find_group("flow");
  EXPECT_EQ(layout.offset(radon, 0), 0);
  EXPECT_EQ(layout.offset(st, 0), 30);
  EXPECT_EQ(layout.offset(laws, 0), 45);
  EXPECT_EQ(layout.offset(flow, 0), 53);
  EXPECT_EQ(layout.offset(radon, 1), 58);
  EXPECT_EQ(layout.offset(flow, 104), 104 * 58 + 53);
  EXPECT_EQ(layout.offset(layout.find_group("command_history")), 6090);
  EXPECT_EQ(layout.offset(layout.find_group("drift")), 6097);
  EXPECT_EQ(layout.offset(layout.find_group("yaw_deviation")), 6098);
  EXPECT_EQ(layout.group_total(radon), 3150);
  EXPECT_EQ(layout.group_total(layout.find_group("drift")), 1);
}

TEST(FeatureLayout, DroppingAGroupClosesTheOffsets) {
  GroupSelection sel;
  sel.flow = false;
  const auto layout = FeatureLayout::paper(15, 7, sel);
  EXPECT_EQ(layout.dim(), 105 * 53 + 9);
  EXPECT_FALSE(layout.has_group("flow"));
  EXPECT_EQ(layout.offset(layout.find_group("command_history")), 105 * 53);
}

TEST(FeatureLayout, FeatureNamesAndGroupsFollowLayoutOrder) {
  const auto layout = FeatureLayout::paper(2, 1);
  EXPECT_EQ(layout.feature_name(0), "radon[0]");
  EXPECT_EQ(layout.feature_name(29), "radon[29]");
  EXPECT_EQ(layout.feature_name(30), "structure_tensor[0]");
  EXPECT_EQ(layout.feature_name(58), "radon[30]");
  EXPECT_EQ(layout.feature_name(58 + 53), "flow[5]");
  EXPECT_EQ(layout.feature_name(116), "command_history[0]");
  EXPECT_EQ(layout.feature_name(124), "yaw_deviation[0]");
  const auto groups = layout.group_of_features();
  const auto windows = layout.window_of_features();
  EXPECT_EQ(groups[58 + 31], layout.find_group("structure_tensor"));
  EXPECT_EQ(windows[58 + 31], 1);
  EXPECT_EQ(windows[116], -1);
}

TEST(FeatureLayout, JsonRoundTripAndCorruptionIsAnError) {
  GroupSelection sel;
  sel.radon = false;
  const auto layout = FeatureLayout::paper(4, 3, sel);
  const auto j = layout.to_json();
  EXPECT_EQ(FeatureLayout::from_json(j), layout);
  auto bad = j;
  bad["dim"] = 12;
  EXPECT_THROW(FeatureLayout::from_json(bad, "model.json"), Error);
  auto missing = j;
  missing.erase("groups");
  try {
    FeatureLayout::from_json(missing, "model.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.json"), std::string::npos);
  }
}

TEST(FeatureLayout, InvalidGroupsAreRejected) {
  EXPECT_THROW(FeatureLayout(1, 1, {{"a", 2, true}, {"a", 3, true}}), Error);
  EXPECT_THROW(FeatureLayout(1, 1, {{"f", 2, false}, {"v", 3, true}}), Error);
  EXPECT_THROW(FeatureLayout(0, 1, {}), Error);
}

}  // namespace
}  // namespace forestpilot
