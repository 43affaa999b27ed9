#include "forestpilot/learning/blas.hpp"

#include <cblas.h>

#include <cassert>

// LAPACK's Fortran entry points (OpenBLAS ships them; no LAPACKE needed).
extern "C" {
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info);
void dpotrs_(const char* uplo, const int* n, const int* nrhs, const double* a, const int* lda,
             double* b, const int* ldb, int* info);
}

namespace forestpilot::learning::blas {
namespace {

CBLAS_UPLO uplo(Triangle tri) {
  return tri == Triangle::kUpper ? CblasUpper : CblasLower;
}
char uplo_char(Triangle tri) {
  return tri == Triangle::kUpper ? 'U' : 'L';
}

// the thread count is global state of OpenBLAS: set it before every call
void fix_threads() {
  openblas_set_num_threads(kBlasThreads);
}

}  // namespace

void syrk(Triangle tri, int n, int k, float alpha, const float* a, int lda, float beta, float* c,
          int ldc) {
  fix_threads();
  cblas_ssyrk(CblasColMajor, uplo(tri), CblasNoTrans, n, k, alpha, a, lda, beta, c, ldc);
}

void syrk(Triangle tri, int n, int k, double alpha, const double* a, int lda, double beta,
          double* c, int ldc) {
  fix_threads();
  cblas_dsyrk(CblasColMajor, uplo(tri), CblasNoTrans, n, k, alpha, a, lda, beta, c, ldc);
}

void symv(Triangle tri, int n, double alpha, const double* c, int ldc, const double* x, double beta,
          double* y) {
  fix_threads();
  cblas_dsymv(CblasColMajor, uplo(tri), n, alpha, c, ldc, x, 1, beta, y, 1);
}

bool potrf(Triangle tri, int n, double* c, int ldc) {
  fix_threads();
  const char u = uplo_char(tri);
  int info = 0;
  dpotrf_(&u, &n, c, &ldc, &info);
  assert(info >= 0);
  return info == 0;
}

void potrs(Triangle tri, int n, int nrhs, const double* c, int ldc, double* b, int ldb) {
  fix_threads();
  const char u = uplo_char(tri);
  int info = 0;
  dpotrs_(&u, &n, &nrhs, c, &ldc, b, &ldb, &info);
  assert(info == 0);
}

}  // namespace forestpilot::learning::blas
