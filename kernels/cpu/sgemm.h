// One thread's fp32 GEMM for the native CPU backend (callers split rows over the pool):
// C[m, n] = A[m, k] * B + beta * C, all row-major, B either [k, n] or (trans_b) [n, k].
// OpenBLAS where libopenblas.so.0 is installed, loaded at run time (its kernels are picked for
// the CPU: AVX-512 on this machine, ~5x Eigen's AVX2 code at the encoder's and transformer's
// shapes), else Eigen; POMONA_GEMM=eigen asks for Eigen.
#pragma once
#include <cstdint>

namespace pomona {

void Sgemm(bool trans_b, int64_t m, int64_t n, int64_t k, const float* A, int64_t lda, const float* B, int64_t ldb,
           float beta, float* C, int64_t ldc);
// "OpenBLAS 0.3.21 (SkylakeX)" or "Eigen", for `pomona devices` and the bench labels.
const char* SgemmBackend();

}  // namespace pomona
