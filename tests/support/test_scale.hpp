#pragma once
// The scale a long test runs at. A statistical test over many metres or seeds, or a flight in real
// time, keeps a short form in the test command and its full form in scripts/measure.sh, which
// writes the numbers the README and docs quote:
//   small  the sanitizer build (FORESTPILOT_SANITIZED): the mechanism, at a few times the cost of
//          an optimized run, not the statistics
//   short  the optimized build in the test command (scripts/test.sh)
//   full   FORESTPILOT_TEST_SCALE=full (scripts/measure.sh)
#include <cstdlib>
#include <string_view>

namespace forestpilot::testing {

enum class TestScale { small, short_form, full };

inline TestScale test_scale() {
  const char* scale = std::getenv("FORESTPILOT_TEST_SCALE");
  if (scale != nullptr && std::string_view(scale) == "full") return TestScale::full;
#ifdef FORESTPILOT_SANITIZED
  return TestScale::small;
#else
  return TestScale::short_form;
#endif
}

// `small`, `short_form` or `full`, by the scale this test runs at.
template <typename T>
T by_scale(T small, T short_form, T full) {
  switch (test_scale()) {
    case TestScale::small:
      return small;
    case TestScale::short_form:
      return short_form;
    case TestScale::full:
      return full;
  }
  return full;
}

}  // namespace forestpilot::testing
