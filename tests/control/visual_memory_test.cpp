// Tests src/forestpilot/control/visual_memory.cpp.
#include "forestpilot/control/visual_memory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "forestpilot/vision/feature_extractor.hpp"

namespace forestpilot {
namespace {

FeatureLayout memory_layout(std::vector<double> taus, int nx = 3, int ny = 2) {
  FeatureOptions o;
  o.grid_x = nx;
  o.grid_y = ny;
  o.memory_s = std::move(taus);
  return o.layout();
}

// Sets every visual value of window (row r, column c), value k, to f(r, c, k).
template <class F>
void fill_visual(const FeatureLayout& layout, std::vector<float>& v, F f) {
  for (int r = 0; r < layout.grid_y(); ++r)
    for (int c = 0; c < layout.grid_x(); ++c)
      for (int k = 0; k < layout.window_stride(); ++k)
        v[static_cast<std::size_t>((r * layout.grid_x() + c) * layout.window_stride() + k)] =
            static_cast<float>(f(r, c, k));
}

TEST(VisualMemory, LayoutHoldsOneColumnProfilePerTimeConstant) {
  const FeatureLayout layout = memory_layout({0.5, 2.0});
  const FeatureLayout paper = FeatureLayout::paper(3, 2);
  EXPECT_EQ(layout.dim(), paper.dim() + 2 * 3 * paper.window_stride());
  const int g = layout.find_group("memory_0.5s");
  ASSERT_GE(g, 0);
  EXPECT_FALSE(layout.groups()[g].per_window);
  EXPECT_EQ(layout.groups()[g].size, 3 * 58);
  EXPECT_GE(layout.find_group("memory_2s"), 0);
  // the layout says what it holds, and round-trips through its JSON
  EXPECT_EQ(FeatureLayout::from_json(layout.to_json()), layout);
  EXPECT_NE(layout, memory_layout({0.5, 4.0}));
}

TEST(VisualMemory, FirstFrameStartsTheAveragesAtItsColumnMeans) {
  const FeatureLayout layout = memory_layout({0.5});
  VisualMemory memory(layout);
  std::vector<float> v(layout.dim(), 0.0f);
  fill_visual(layout, v, [](int r, int c, int k) { return 10.0 * c + k + (r == 0 ? 1.0 : -1.0); });
  memory.update(v, 0.0);
  const int off = layout.offset(layout.find_group("memory_0.5s"));
  const int stride = layout.window_stride();
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < stride; ++k)
      ASSERT_FLOAT_EQ(v[off + c * stride + k], static_cast<float>(10.0 * c + k)) << c << " " << k;
}

TEST(VisualMemory, AveragesDecayWithTheirTimeConstants) {
  const FeatureLayout layout = memory_layout({0.5, 2.0});
  VisualMemory memory(layout);
  std::vector<float> v(layout.dim(), 0.0f);
  fill_visual(layout, v, [](int, int, int) { return 1.0; });
  memory.update(v, 0.0);  // a tree in view...
  fill_visual(layout, v, [](int, int, int) { return 0.0; });
  const double dt = 0.1;
  for (int i = 0; i < 10; ++i) memory.update(v, dt);  // ...then 1 s of nothing
  const int fast = layout.offset(layout.find_group("memory_0.5s"));
  const int slow = layout.offset(layout.find_group("memory_2s"));
  EXPECT_NEAR(v[fast], std::exp(-1.0 / 0.5), 1e-6);
  EXPECT_NEAR(v[slow], std::exp(-1.0 / 2.0), 1e-6);
  EXPECT_FLOAT_EQ(v[0], 0.0f);  // the current frame is what it is

  // a new segment starts over from its first frame
  memory.reset();
  fill_visual(layout, v, [](int, int, int) { return 3.0; });
  memory.update(v, 5.0);
  EXPECT_FLOAT_EQ(v[fast], 3.0f);
  EXPECT_FLOAT_EQ(v[slow], 3.0f);
}

TEST(VisualMemory, WithoutMemoryGroupsItWritesNothing) {
  const FeatureLayout layout = FeatureLayout::paper(3, 2);
  VisualMemory memory(layout);
  EXPECT_TRUE(memory.empty());
  std::vector<float> v(layout.dim(), 2.0f);
  memory.update(v, 0.1);
  for (float x : v) ASSERT_EQ(x, 2.0f);
}

TEST(FeatureOptions, BeyondThePaperOptionsAreChecked) {
  FeatureOptions o;
  EXPECT_TRUE(o.is_valid());
  o.memory_s = {2.0, 0.5};
  EXPECT_EQ(o.is_valid().message(), "memory_s must be increasing");
  o.memory_s = {-1.0};
  EXPECT_EQ(o.is_valid().message(), "memory_s must be in (0, 60] s (got -1.000000 s)");
  o.memory_s = {0.5};
  o.lookahead_s = 2.0;
  EXPECT_EQ(o.is_valid().message(), "lookahead_s must be in [0, 1] s (got 2.000000 s)");
  o.lookahead_s = 0.1;
  EXPECT_TRUE(o.is_valid());
  // the names carry the exact seconds
  EXPECT_EQ(seconds_group_name(kMemoryPrefix, 0.25), "memory_0.25s");
  EXPECT_EQ(seconds_of_group("memory_0.25s", kMemoryPrefix), 0.25);
  EXPECT_FALSE(seconds_of_group("memory_s", kMemoryPrefix));
  EXPECT_FALSE(seconds_of_group("memory_-1s", kMemoryPrefix));
  EXPECT_FALSE(seconds_of_group("radon", kMemoryPrefix));
}

}  // namespace
}  // namespace forestpilot
