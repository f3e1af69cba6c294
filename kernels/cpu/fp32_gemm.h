// One thread's fp32 GEMM on AVX-512F for the native backend's weight layers: B packed once in
// 64-column groups, a register tile of MR rows x NB 16-column blocks of sums in zmm registers,
// A's rows read in place (a sparse convolution's gathered neighbours need no copy). At the
// transformer's shapes (k 256, 64-row blocks) it takes about half the time of OpenBLAS with its
// AVX2 kernels (BM_gemm/native 1.31 ms against native_sgemm 2.51 ms at 256 pairs, N 256, on an
// AMD EPYC with AVX-512). CPUs without AVX-512 keep Sgemm (kernels/cpu/sgemm.h).
#pragma once
#include <cstdint>
#include <vector>

namespace pomona {

struct Fp32Weights {
  uint32_t k = 0, n = 0;
  // Group g (columns 64g .. 64g + w, w = min(64, n - 64g) rounded up to 16) at g * k * 64:
  // k rows of w floats, zero past n.
  std::vector<float> data;
  // B [k, n] row-major.
  static Fp32Weights Pack(const float* B, uint32_t k, uint32_t n);
};

// AVX-512F with the OS's zmm state (runtime/cpu_features.h).
bool Fp32TilesAvailable();
// Available, and not declined with POMONA_GEMM=blas or eigen (fp32 layers through Sgemm then).
bool Fp32TilesWanted();

// C[dst[i], :n] += sum_j rows[i][j] * B[j, :] for i < m, as GemmBf16ScatterAdd (the dst[i]
// distinct). Only callable where Fp32TilesAvailable().
void GemmFp32ScatterAdd(const float* const* rows, const uint32_t* dst, uint32_t m, const Fp32Weights& B, float* C,
                        uint32_t ldc);

}  // namespace pomona
