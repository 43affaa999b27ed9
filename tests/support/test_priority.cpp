// Linked into every GoogleTest executable (forestpilot_test in cmake/ForestpilotTargets.cmake).
// CTest sets FORESTPILOT_TEST_NICE for the CPU-bound tests, so that they yield the cores to a test
// that runs in real time beside them (an emulator's flight, a server a browser talks to). Unset, as
// in a run by hand, the test keeps the priority it was started with.
#include <sys/resource.h>

#include <cstdlib>

namespace {

const bool lowered = [] {
  const char* nice = std::getenv("FORESTPILOT_TEST_NICE");
  if (nice == nullptr) return false;
  const int increment = std::atoi(nice);
  return increment > 0 && setpriority(PRIO_PROCESS, 0, increment) == 0;
}();

}  // namespace
