// The bf16 GEMM's two instruction-set paths behind GemmBf16ScatterAdd (bf16_gemm.h); only their
// kernel functions carry the AMX / AVX-512 target, so the rest of the library (and any inline
// code the linker may share between files) stays at the build's baseline ISA.
#pragma once
#include <cstdint>

#include "kernels/cpu/bf16_gemm.h"

namespace pomona::bf16 {

// A's m rows as bf16 into out[mp, kp]: k padded with zeros to kp, rows m..mp-1 all zeros.
void PackRows(const float* const* rows, uint32_t m, uint32_t k, uint32_t kp, uint32_t mp, uint16_t* out);

void ScatterAddAmx(const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                   uint32_t ldc);
void ScatterAddAvx512(const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                      uint32_t ldc);
// The same over rows already in bf16 (kp each).
void ScatterAddRowsAmx(const uint16_t* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                       uint32_t ldc);
void ScatterAddRowsAvx512(const uint16_t* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                          uint32_t ldc);
// A [m, k] into out [m, kp] with VCVTNE2PS2BF16.
void ToRowsAvx512(const float* A, uint64_t m, uint32_t k, uint32_t kp, uint16_t* out);

}  // namespace pomona::bf16
