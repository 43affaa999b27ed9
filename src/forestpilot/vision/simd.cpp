#include "forestpilot/vision/simd.hpp"

#include <cstdlib>
#include <string>

#include "forestpilot/core/error.hpp"

namespace forestpilot::simd {

namespace detail {
std::atomic<int> active{kUnresolved};
}  // namespace detail

const char* to_string(Isa isa) {
  return isa == Isa::avx2 ? "avx2" : "baseline";
}

bool supported(Isa isa) {
  if (isa == Isa::baseline) return true;
#if FORESTPILOT_SIMD_DISPATCH
  // AVX2 in the CPU and its registers saved by the OS (the check looks at both)
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

Isa isa_from_environment(const char* value) {
  const std::string text = value ? value : "";
  if (text.empty() || text == "auto") return supported(Isa::avx2) ? Isa::avx2 : Isa::baseline;
  if (text == "baseline") return Isa::baseline;
  if (text == "avx2") {
    if (supported(Isa::avx2)) return Isa::avx2;
    throw Error(
        std::string("FORESTPILOT_SIMD=avx2, but ") +
        (FORESTPILOT_SIMD_DISPATCH ? "this CPU has no AVX2" : "this build has no AVX2 kernels") +
        "; unset it or set it to baseline");
  }
  throw Error("FORESTPILOT_SIMD=" + text +
              " is not a setting; use baseline, avx2 or auto (or leave it unset)");
}

Isa detail::resolve() {
  const Isa isa = isa_from_environment(std::getenv("FORESTPILOT_SIMD"));
  // a set_isa() in another thread meanwhile wins
  int expected = kUnresolved;
  active.compare_exchange_strong(expected, static_cast<int>(isa), std::memory_order_relaxed);
  return static_cast<Isa>(active.load(std::memory_order_relaxed));
}

void set_isa(Isa isa) {
  if (!supported(isa))
    throw Error(std::string("the ") + to_string(isa) + " kernels cannot run here (" +
                (FORESTPILOT_SIMD_DISPATCH ? "the CPU lacks it" : "not in this build") + ")");
  detail::active.store(static_cast<int>(isa), std::memory_order_relaxed);
}

}  // namespace forestpilot::simd
