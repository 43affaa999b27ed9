// Progress lines from deep code: the caller decides where they go (the command line prints them on
// stderr with the elapsed time; tests collect them). Deep code never prints.
#pragma once

#include <functional>
#include <string_view>

namespace forestpilot {

using ProgressFn = std::function<void(std::string_view)>;

}  // namespace forestpilot
