// The bf16 GEMM's packing and its dispatch to the instruction-set paths.
#include "kernels/cpu/bf16_gemm.h"

#include <cstdlib>
#include <cstring>

#include "kernels/cpu/bf16_gemm_paths.h"

namespace pomona {
namespace {

uint16_t ToBf16(float f) {  // round to nearest even, as VCVTNE2PS2BF16 does
  uint32_t u;
  std::memcpy(&u, &f, 4);
  if ((u & 0x7fffffffu) > 0x7f800000u) return uint16_t((u >> 16) | 0x40);  // NaN stays NaN
  u += 0x7fffu + ((u >> 16) & 1u);
  return uint16_t(u >> 16);
}

uint32_t RoundUp(uint32_t x, uint32_t m) { return (x + m - 1) / m * m; }

}  // namespace

Bf16Weights Bf16Weights::Pack(const float* B, uint32_t k, uint32_t n) {
  Bf16Weights w;
  w.k = k;
  w.n = n;
  w.kp = RoundUp(k, 32);
  w.np = RoundUp(n, 16);
  w.data.assign(size_t{w.kp} * w.np, 0);
  const uint32_t nblocks = w.np / 16;
  for (uint32_t kk = 0; kk < k; ++kk)
    for (uint32_t c = 0; c < n; ++c) {
      const float v = B[size_t{kk} * n + c];
      const size_t tile = size_t{kk / 32} * nblocks + c / 16;
      w.data[(tile * 16 + (kk % 32) / 2) * 32 + 2 * (c % 16) + kk % 2] = ToBf16(v);
    }
  return w;
}

void GemmBf16ScatterAdd(Bf16Isa isa, const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B,
                        float* C, uint32_t ldc) {
  if (m == 0) return;
  if (isa == Bf16Isa::kNone || !Bf16IsaAvailable(isa)) std::abort();
  if (isa == Bf16Isa::kAmx)
    bf16::ScatterAddAmx(rows, dst, m, B, C, ldc);
  else
    bf16::ScatterAddAvx512(rows, dst, m, B, C, ldc);
}

uint32_t Bf16RowLength(uint32_t k) { return RoundUp(k, 32); }

void ToBf16Rows(const float* A, uint64_t m, uint32_t k, uint16_t* out) {
  const uint32_t kp = Bf16RowLength(k);
  if (Bf16IsaAvailable(Bf16Isa::kAvx512)) return bf16::ToRowsAvx512(A, m, k, kp, out);
  for (uint64_t i = 0; i < m; ++i)
    for (uint32_t j = 0; j < kp; ++j) out[i * kp + j] = j < k ? ToBf16(A[i * k + j]) : 0;
}

void GemmBf16RowsScatterAdd(Bf16Isa isa, const uint16_t* const* rows, const uint32_t* dst, uint32_t m,
                            const Bf16Weights& B, float* C, uint32_t ldc) {
  if (m == 0) return;
  if (isa == Bf16Isa::kNone || !Bf16IsaAvailable(isa)) std::abort();
  if (isa == Bf16Isa::kAmx)
    bf16::ScatterAddRowsAmx(rows, dst, m, B, C, ldc);
  else
    bf16::ScatterAddRowsAvx512(rows, dst, m, B, C, ldc);
}

}  // namespace pomona
