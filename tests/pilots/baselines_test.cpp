// Tests src/forestpilot/pilots/baselines.cpp.
#include "forestpilot/pilots/baselines.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

TEST(FlowBalancePilot, SteersAwayFromTheSideWithMoreFlow) {
  const auto layout = FeatureLayout::paper();
  FlowBalancePilot pilot(layout);
  std::vector<float> v(layout.dim(), 0.0f);
  const int flow = layout.find_group("flow");
  // strong flow in the left columns (something near on the left)
  for (int wy = 0; wy < 7; ++wy)
    for (int wx = 0; wx < 4; ++wx) v[layout.offset(flow, wy * 15 + wx) + 2] = 5.0f;
  Observation obs;
  const double u = pilot.decide({obs, v, 0.0});
  EXPECT_LT(u, -0.5);  // to the right
  for (int wy = 0; wy < 7; ++wy)
    for (int wx = 0; wx < 15; ++wx) v[layout.offset(flow, wy * 15 + wx) + 2] = wx > 10 ? 5.0f : 0.f;
  EXPECT_GT(pilot.decide({obs, v, 0.0}), 0.5);
}

TEST(FlowBalancePilot, NeedsTheFlowGroup) {
  GroupSelection sel;
  sel.flow = false;
  EXPECT_THROW(FlowBalancePilot(FeatureLayout::paper(15, 7, sel)), Error);
}

}  // namespace
}  // namespace forestpilot
