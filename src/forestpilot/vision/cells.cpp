#include "forestpilot/vision/cells.hpp"

#include <algorithm>
#include <cassert>

namespace forestpilot {

CellAxis make_cell_axis(int n, int size, int stride) {
  CellAxis axis;
  for (int i = 0; i < n; ++i) {
    axis.bounds.push_back(i * stride);
    axis.bounds.push_back(i * stride + size);
  }
  std::sort(axis.bounds.begin(), axis.bounds.end());
  axis.bounds.erase(std::unique(axis.bounds.begin(), axis.bounds.end()), axis.bounds.end());
  // windows overlap or touch (stride <= size), so consecutive bounds leave no gap
  for (int i = 0; i < n; ++i) {
    const auto b = std::lower_bound(axis.bounds.begin(), axis.bounds.end(), i * stride);
    const auto e = std::lower_bound(axis.bounds.begin(), axis.bounds.end(), i * stride + size);
    axis.first.push_back(static_cast<int>(b - axis.bounds.begin()));
    axis.last.push_back(static_cast<int>(e - axis.bounds.begin()));
    assert(axis.last.back() > axis.first.back());
  }
  return axis;
}

CellGrid make_cell_grid(const WindowGrid& grid) {
  return {make_cell_axis(grid.nx, grid.width, grid.stride_x),
          make_cell_axis(grid.ny, grid.height, grid.stride_y)};
}

}  // namespace forestpilot
