// Runtime CPU dispatch for the per-pixel kernels.
//
// Shipped builds target baseline x86-64 (SSE2); no -march=native. A per-pixel kernel is written
// once, marked FORESTPILOT_PIXEL_KERNEL (always inlined), and called through
//
//     simd::run_kernel<kernel>(args...);
//
// which runs one of two copies compiled from it: the baseline one, or one compiled with
// __attribute__((target("avx2"))) (x86-64 with GCC or Clang). AVX2 without FMA: the same operations
// in the same order, so both copies give bit-identical results (tests/vision/simd_test.cpp compares
// whole feature vectors). Elsewhere, or with -DFORESTPILOT_NO_DISPATCH, there is only the baseline.
//
// The copy is chosen once, at the first FeatureExtractor (or kernel call): AVX2 when the CPU has
// it. The environment variable FORESTPILOT_SIMD overrides that: `baseline` (the SSE2 copy on any
// CPU), `avx2` (an error on a CPU without it) or `auto` (the default). Tests and benchmarks switch
// with simd::set_isa(). Choosing costs one relaxed atomic load and a branch per kernel call (a
// kernel does a row or more).
#pragma once

#include <atomic>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(FORESTPILOT_NO_DISPATCH)
#define FORESTPILOT_SIMD_DISPATCH 1
#else
#define FORESTPILOT_SIMD_DISPATCH 0
#endif

// Marks a kernel's body: inlined into each copy, which gives it that copy's instruction set.
#define FORESTPILOT_PIXEL_KERNEL [[gnu::always_inline]] inline

namespace forestpilot::simd {

enum class Isa : int { baseline = 0, avx2 = 1 };

// "baseline", "avx2".
const char* to_string(Isa isa);

// Whether the kernels can run `isa` here: the baseline always; AVX2 when this build has the AVX2
// copies and the CPU has AVX2.
bool supported(Isa isa);

// The ISA that FORESTPILOT_SIMD asks for: `value` is the variable's text (nullptr when unset).
// Unset, empty or "auto": the best supported. Throws forestpilot::Error for another value or for
// "avx2" where it is not supported, naming the variable and the values that work.
Isa isa_from_environment(const char* value);

// Makes the kernels run `isa` from now on, in every thread (tests, benchmarks). Throws
// forestpilot::Error when it is not supported. Not meant to be called while another thread
// computes features: a frame could mix both copies (which give the same bits anyway).
void set_isa(Isa isa);

namespace detail {
inline constexpr int kUnresolved = -1;
extern std::atomic<int> active;  // an Isa, or kUnresolved
Isa resolve();
}  // namespace detail

// The ISA the kernels run; chosen from FORESTPILOT_SIMD and the CPU on the first call (which
// throws what isa_from_environment() throws).
inline Isa active_isa() {
  const int isa = detail::active.load(std::memory_order_relaxed);
  return isa == detail::kUnresolved ? detail::resolve() : static_cast<Isa>(isa);
}

#if FORESTPILOT_SIMD_DISPATCH
// The two copies of `kernel`: each inlines it (FORESTPILOT_PIXEL_KERNEL) and compiles it for its
// instruction set.
template <auto kernel, typename... Args>
[[gnu::noinline]] void run_baseline(Args... args) {
  kernel(args...);
}
template <auto kernel, typename... Args>
[[gnu::noinline, gnu::target("avx2")]] void run_avx2(Args... args) {
  kernel(args...);
}

// Calls `kernel`'s copy for the active ISA.
template <auto kernel, typename... Args>
inline void run_kernel(Args... args) {
  if (active_isa() == Isa::avx2)
    run_avx2<kernel>(args...);
  else
    run_baseline<kernel>(args...);
}
#else
template <auto kernel, typename... Args>
inline void run_kernel(Args... args) {
  kernel(args...);
}
#endif

}  // namespace forestpilot::simd
