// One thread's bf16 GEMM for the native CPU backend: C[m, n] = A[m, k] * B[k, n] with A and B
// rounded to bf16 (round to nearest even) and the products summed in fp32. Each product sum
// carries ~2e-3 relative error (bf16 keeps 8 mantissa bits) where fp32's carries ~1e-7. Two
// paths (runtime/cpu_features.h): AMX-BF16 tiles (bf16_gemm_amx.cpp) and AVX512-BF16's
// VDPBF16PS on zmm registers (bf16_gemm_avx512.cpp). Callers choose bf16 through
// Context::bf16(); BM_sparse_conv/native against native_fp32 measures each against OpenBLAS.
#pragma once
#include <cstdint>
#include <vector>

#include "runtime/cpu_features.h"

namespace pomona {

// B packed once in the AMX tiles' layout, which the AVX-512 path reads too: 32-deep k blocks x
// 16-wide n blocks, each 16 rows of (k, k+1) pairs, i.e. one zmm register of 16 columns' pairs per
// row, zero-padded to whole blocks.
struct Bf16Weights {
  uint32_t k = 0, n = 0, kp = 0, np = 0;
  std::vector<uint16_t> data;
  // B [k, n] row-major.
  static Bf16Weights Pack(const float* B, uint32_t k, uint32_t n);
};

// C[dst[i], :] += sum_j rows[i][j] * B[j, :] for i < m: rows[i] points at k floats (a sparse
// convolution's gathered neighbours), dst[i] names the output row (C is [*, ldc], n columns
// added; the dst[i] are distinct), so the gather, the GEMM and the scatter-add are one pass.
// isa is kAvx512 or kAmx, and only callable where Bf16IsaAvailable(isa).
void GemmBf16ScatterAdd(Bf16Isa isa, const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B,
                        float* C, uint32_t ldc);

// A [m, k] row-major rounded to bf16 once, row i at out + i * Bf16RowLength(k), zero past k: the
// rows GemmBf16RowsScatterAdd reads, for inputs several products share (a sparse convolution's
// input row is a neighbour at up to 27 offsets). Where Bf16IsaAvailable(kAvx512), else scalar.
uint32_t Bf16RowLength(uint32_t k);
void ToBf16Rows(const float* A, uint64_t m, uint32_t k, uint16_t* out);
// GemmBf16ScatterAdd over rows already in bf16 (rows[i] points at Bf16RowLength(B.k) of them).
void GemmBf16RowsScatterAdd(Bf16Isa isa, const uint16_t* const* rows, const uint32_t* dst, uint32_t m,
                            const Bf16Weights& B, float* C, uint32_t ldc);

// The transformer's branch-output GEMMs (out, fc1, fc2) use it too, through Gemm's bf16 option
// (kernels/nn/gemm.h): each row its own source row and destination, C prefilled with the bias.

}  // namespace pomona
