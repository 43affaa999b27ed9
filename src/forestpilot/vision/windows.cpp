#include "forestpilot/vision/windows.hpp"

#include <cstdio>

#include "forestpilot/core/error.hpp"

namespace forestpilot {

// The smallest window we compute features over (px): below this the 3x3 filters see only border.
constexpr int kMinWindowSide = 4;

WindowGrid make_window_grid(int image_width, int image_height, int nx, int ny) {
  if (nx < 1 || ny < 1)
    throw Error("window grid " + std::to_string(nx) + "x" + std::to_string(ny) +
                ": both counts must be at least 1, e.g. --grid 15x7");
  WindowGrid g;
  g.image_width = image_width;
  g.image_height = image_height;
  g.nx = nx;
  g.ny = ny;
  g.width = 2 * image_width / (nx + 1);
  g.height = 2 * image_height / (ny + 1);
  g.stride_x = g.width / 2;
  g.stride_y = g.height / 2;
  if (g.width < kMinWindowSide || g.height < kMinWindowSide)
    throw Error("window grid " + std::to_string(nx) + "x" + std::to_string(ny) + " on a " +
                std::to_string(image_width) + "x" + std::to_string(image_height) + " image gives " +
                std::to_string(g.width) + "x" + std::to_string(g.height) +
                " px windows; each needs at least " + std::to_string(kMinWindowSide) +
                " px a side: use fewer windows or a larger image");
  return g;
}

void parse_grid(const std::string& text, int& nx, int& ny, const std::string& option) {
  int a = 0, b = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%dx%d%c", &a, &b, &tail) != 2 || a < 1 || b < 1)
    throw Error(option + " '" + text + "': expected two positive counts as NXxNY, e.g. 15x7");
  nx = a;
  ny = b;
}

}  // namespace forestpilot
