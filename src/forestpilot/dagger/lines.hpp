// Where flights start outdoors: the unbounded forest is cut into areas of parallel start lines
// 100 m apart, heading +x, so that no test flight flies forest a training flight saw.
//
//     training     y = 100 m * index,            index 0 .. 199  (0 <= y < 20 km)
//     test         y = 20 km + 100 m * index,    index >= 0      (y >= 20 km)
//     validation   y = -40 km - 100 m * index,   index >= 0      (y <= -40 km)
//
// Separation holds by construction: a training line past the training area is an error (naming
// the options that ask for it), not a flight over the test lines.
#pragma once

#include <cstdint>
#include <string>

namespace forestpilot {

enum class LineArea { training, test, validation };

inline constexpr double kLineSpacing_m = 100.0;
inline constexpr std::int64_t kTrainingLines = 200;  // 0 <= y < 20 km
inline constexpr double kTestAreaStart_m = 20000.0;
inline constexpr double kValidationAreaStart_m = -40000.0;

// The y of start line `index` of `area`. Throws forestpilot::Error for a negative index, or a
// training index past the area; `why` names the options that chose the line.
double start_line_y(LineArea area, std::int64_t index, const std::string& why);

}  // namespace forestpilot
