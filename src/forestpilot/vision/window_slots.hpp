// Where a visual group writes its values: window k's values start at base + k * stride + offset.
#pragma once

namespace forestpilot {

struct WindowSlots {
  float* base = nullptr;
  int stride = 0;  // values per window in the vector
  int offset = 0;  // the group's offset inside a window
  float* at(int window) const { return base + window * stride + offset; }
};

}  // namespace forestpilot
