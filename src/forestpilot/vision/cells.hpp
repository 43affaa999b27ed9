// Cells: the pieces that overlapping windows are made of.
//
// The window grid's left and right edges cut the image into column segments, its top and bottom
// edges into row segments; a cell is one column segment by one row segment, and every window is
// the union of a rectangle of cells (2 x 2 cells when the window size is even). Sums over windows
// (structure-tensor histograms, Laws energies, flow statistics) are therefore computed once per
// cell and added up per window, so the overlap costs nothing. Pixels that no window covers (the
// right and bottom remainder of some image sizes) belong to no cell.
#pragma once

#include <vector>

#include "forestpilot/vision/windows.hpp"

namespace forestpilot {

struct CellAxis {
  std::vector<int> bounds;       // segment k covers pixels [bounds[k], bounds[k+1])
  std::vector<int> first, last;  // window i covers segments [first[i], last[i])
  int segments() const { return static_cast<int>(bounds.size()) - 1; }
};

// The segments of one axis for `n` windows of `size` pixels at `stride`.
CellAxis make_cell_axis(int n, int size, int stride);

struct CellGrid {
  CellAxis x;
  CellAxis y;
  int cols() const { return x.segments(); }
  int rows() const { return y.segments(); }
  int count() const { return cols() * rows(); }
};

CellGrid make_cell_grid(const WindowGrid& grid);

}  // namespace forestpilot
