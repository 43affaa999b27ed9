// Tests src/forestpilot/vision/windows.cpp.
#include "forestpilot/vision/windows.hpp"

#include <gtest/gtest.h>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

TEST(WindowGrid, PaperGridOn320x240) {
  const auto g = make_window_grid(320, 240, 15, 7);
  EXPECT_EQ(g.width, 40);
  EXPECT_EQ(g.height, 60);
  EXPECT_EQ(g.stride_x, 20);
  EXPECT_EQ(g.stride_y, 30);
  EXPECT_EQ(g.x0(14) + g.width, 320);
  EXPECT_EQ(g.y0(6) + g.height, 240);
}

TEST(WindowGrid, PaperGridOn640x360) {
  const auto g = make_window_grid(640, 360, 15, 7);
  EXPECT_EQ(g.width, 80);
  EXPECT_EQ(g.height, 90);
  EXPECT_EQ(g.stride_x, 40);
  EXPECT_EQ(g.stride_y, 45);
  EXPECT_LE(g.x0(14) + g.width, 640);
  EXPECT_LE(g.y0(6) + g.height, 360);
}

TEST(WindowGrid, OddSizesStayInsideTheImage) {
  const auto g = make_window_grid(333, 211, 9, 5);
  EXPECT_EQ(g.width, 66);
  EXPECT_EQ(g.height, 70);
  EXPECT_LE(g.x0(8) + g.width, 333);
  EXPECT_LE(g.y0(4) + g.height, 211);
}

TEST(WindowGrid, GridTheImageCannotHoldIsAnError) {
  EXPECT_THROW(make_window_grid(20, 20, 15, 7), Error);
  EXPECT_THROW(make_window_grid(320, 240, 0, 7), Error);
}

TEST(WindowGrid, ParseGrid) {
  int nx = 0, ny = 0;
  parse_grid("15x7", nx, ny);
  EXPECT_EQ(nx, 15);
  EXPECT_EQ(ny, 7);
  EXPECT_THROW(parse_grid("15", nx, ny), Error);
  EXPECT_THROW(parse_grid("15x7x2", nx, ny), Error);
  EXPECT_THROW(parse_grid("-1x7", nx, ny), Error);
  EXPECT_THROW(parse_grid("axb", nx, ny), Error);
}

}  // namespace
}  // namespace forestpilot
