// The window grid of spec/features.md.
//
// nx x ny windows with 50% overlap: width w = floor(2W / (nx + 1)), height h = floor(2H / (ny +
// 1)), strides w / 2 and h / 2 (integer division), the first window at the top-left corner,
// row-major. 320x240 with 15 x 7 gives 40x60 windows at strides 20 and 30.
#pragma once

#include <string>
#include <vector>

namespace forestpilot {

struct WindowGrid {
  int image_width = 0;
  int image_height = 0;
  int nx = 0;
  int ny = 0;
  int width = 0;     // window width w (px)
  int height = 0;    // window height h (px)
  int stride_x = 0;  // w / 2 (px)
  int stride_y = 0;  // h / 2 (px)

  int count() const { return nx * ny; }
  // Left and top pixel of window (ix, iy).
  int x0(int ix) const { return ix * stride_x; }
  int y0(int iy) const { return iy * stride_y; }
};

// The grid for a W x H image. Throws forestpilot::Error when the image cannot hold it (a window
// narrower or lower than 4 pixels) or when nx, ny < 1.
WindowGrid make_window_grid(int image_width, int image_height, int nx, int ny);

// Parses "15x7" into (nx, ny); throws forestpilot::Error naming `option` on anything else.
void parse_grid(const std::string& text, int& nx, int& ny, const std::string& option = "--grid");

}  // namespace forestpilot
