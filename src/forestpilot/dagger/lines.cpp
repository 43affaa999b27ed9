#include "forestpilot/dagger/lines.hpp"

#include "forestpilot/core/error.hpp"

namespace forestpilot {

double start_line_y(LineArea area, std::int64_t index, const std::string& why) {
  if (index < 0) throw Error(why + ": start line index " + std::to_string(index) + " is negative");
  const double offset = kLineSpacing_m * static_cast<double>(index);
  switch (area) {
    case LineArea::training:
      if (index >= kTrainingLines)
        throw Error(why + " asks for training line " + std::to_string(index + 1) +
                    " at y = " + std::to_string(static_cast<long long>(offset)) +
                    " m, but the training area " + "holds " + std::to_string(kTrainingLines) +
                    " lines (y < 20 km; beyond is the test area); fly fewer iterations or fewer "
                    "flights per iteration");
      return offset;
    case LineArea::test:
      return kTestAreaStart_m + offset;
    case LineArea::validation:
      return kValidationAreaStart_m - offset;
  }
  return offset;
}

}  // namespace forestpilot
