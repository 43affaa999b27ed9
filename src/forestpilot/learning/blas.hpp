// Thin wrappers over the BLAS and LAPACK routines the learner needs (OpenBLAS from Debian).
//
// OpenBLAS picks its kernels at run time for the CPU it runs on (the build stays baseline x86-64).
// Its result depends on how many threads it splits a product over, so every call here first fixes
// that number to kBlasThreads, whatever the rest of the program does: training gives the same
// bits run after run on one machine, whatever --threads says. (A CPU with other kernels, AVX2
// against AVX-512 say, may differ in the last bits.)
//
// Matrices are column-major with leading dimension `ld`; only the named triangle is read or
// written.
#pragma once

namespace forestpilot::learning::blas {

// Number of threads every BLAS call runs on (fixed, so results do not depend on the caller).
inline constexpr int kBlasThreads = 2;

enum class Triangle { kUpper, kLower };

// C = beta * C + alpha * A * A^T on the `tri` triangle of the n x n matrix C; A is n x k.
void syrk(Triangle tri, int n, int k, float alpha, const float* a, int lda, float beta, float* c,
          int ldc);
void syrk(Triangle tri, int n, int k, double alpha, const double* a, int lda, double beta,
          double* c, int ldc);

// y = alpha * C * x + beta * y for the symmetric n x n matrix C stored in its `tri` triangle.
void symv(Triangle tri, int n, double alpha, const double* c, int ldc, const double* x, double beta,
          double* y);

// Cholesky factorization in place of the `tri` triangle; returns false when C is not positive
// definite (LAPACK info > 0).
bool potrf(Triangle tri, int n, double* c, int ldc);
// Solves C x = b in place of b (nrhs columns) with the factor from potrf().
void potrs(Triangle tri, int n, int nrhs, const double* c, int ldc, double* b, int ldb);

}  // namespace forestpilot::learning::blas
