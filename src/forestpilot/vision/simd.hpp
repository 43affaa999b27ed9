// Runtime CPU dispatch for the per-pixel kernels.
//
// Shipped builds target baseline x86-64 (SSE2); no -march=native. A kernel marked
// FORESTPILOT_PIXEL_KERNEL is compiled twice, for AVX2 and for the baseline, and the loader picks
// the one the CPU runs (GCC target_clones, glibc ifunc). AVX2 without FMA: the same operations in
// the same order, so both versions give bit-identical results.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(FORESTPILOT_NO_DISPATCH)
#define FORESTPILOT_PIXEL_KERNEL __attribute__((target_clones("avx2", "default")))
#else
#define FORESTPILOT_PIXEL_KERNEL
#endif
