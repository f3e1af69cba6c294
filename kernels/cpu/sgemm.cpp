#include "kernels/cpu/sgemm.h"

#include <mutex>
#include <string>

#ifdef POMONA_HAVE_OPENBLAS
#include <cblas.h>
#else
#include <Eigen/Core>
#endif

namespace pomona {

#ifdef POMONA_HAVE_OPENBLAS
namespace {
// The pool runs one GEMM per thread: OpenBLAS's own threads would only compete with it.
void SingleThreaded() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}
}  // namespace

void Sgemm(bool trans_b, int64_t m, int64_t n, int64_t k, const float* A, int64_t lda, const float* B, int64_t ldb,
           float beta, float* C, int64_t ldc) {
  if (m <= 0 || n <= 0) return;
  SingleThreaded();
  cblas_sgemm(CblasRowMajor, CblasNoTrans, trans_b ? CblasTrans : CblasNoTrans, int(m), int(n), int(k), 1.f, A,
              int(lda), B, int(ldb), beta, C, int(ldc));
}

const char* SgemmBackend() {
  static const std::string name = std::string("OpenBLAS (") + openblas_get_corename() + ")";
  return name.c_str();
}
#else
void Sgemm(bool trans_b, int64_t m, int64_t n, int64_t k, const float* A, int64_t lda, const float* B, int64_t ldb,
           float beta, float* C, int64_t ldc) {
  if (m <= 0 || n <= 0) return;
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Stride = Eigen::OuterStride<>;
  Eigen::Map<const Mat, 0, Stride> a(A, m, k, Stride(lda));
  Eigen::Map<Mat, 0, Stride> c(C, m, n, Stride(ldc));
  if (beta == 0.f) c.setZero();
  else if (beta != 1.f) c *= beta;
  if (trans_b) {
    Eigen::Map<const Mat, 0, Stride> b(B, n, k, Stride(ldb));
    c.noalias() += a * b.transpose();
  } else {
    Eigen::Map<const Mat, 0, Stride> b(B, k, n, Stride(ldb));
    c.noalias() += a * b;
  }
}

const char* SgemmBackend() { return "Eigen"; }
#endif

}  // namespace pomona
