// Tests src/forestpilot/vision/cells.cpp.
#include "forestpilot/vision/cells.hpp"

#include <gtest/gtest.h>

namespace forestpilot {
namespace {

// Every window is exactly the union of its cells, for even and odd window sizes.
TEST(Cells, WindowsAreUnionsOfTheirCells) {
  for (auto [w, h, nx, ny] :
       {std::tuple{320, 240, 15, 7}, {333, 211, 9, 5}, {640, 360, 15, 7}, {101, 77, 4, 6}}) {
    const auto g = make_window_grid(w, h, nx, ny);
    const auto cells = make_cell_grid(g);
    for (int i = 0; i < nx; ++i) {
      EXPECT_EQ(cells.x.bounds[cells.x.first[i]], g.x0(i));
      EXPECT_EQ(cells.x.bounds[cells.x.last[i]], g.x0(i) + g.width);
    }
    for (int j = 0; j < ny; ++j) {
      EXPECT_EQ(cells.y.bounds[cells.y.first[j]], g.y0(j));
      EXPECT_EQ(cells.y.bounds[cells.y.last[j]], g.y0(j) + g.height);
    }
  }
  const auto paper = make_cell_grid(make_window_grid(320, 240, 15, 7));
  EXPECT_EQ(paper.cols(), 16);
  EXPECT_EQ(paper.rows(), 8);
}

}  // namespace
}  // namespace forestpilot
