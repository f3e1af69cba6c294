// AMX tiles: 8 registers of 16 rows x 64 bytes. Each 32 x 32 block of C takes four fp32 tiles
// (0-3), two of A (4, 5: 16 rows x 32 bf16) and two of B (6, 7: 16 pair-rows x 16 columns), so
// every loaded tile feeds two TDPBF16PS (16 x 16 x 32 products each).
// Only the kernel functions carry the AMX / AVX-512 target: the rest of this file (and any
// library code the linker may share with other files) stays at the build's baseline ISA.
#include "kernels/cpu/bf16_gemm.h"

#include "runtime/cpu_features.h"

#include <cstdlib>
#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define POMONA_AMX 1
#endif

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

#ifdef POMONA_AMX
namespace {

struct alignas(64) TileConfig {
  uint8_t palette = 1, start_row = 0, reserved[14] = {};
  uint16_t colsb[16] = {};
  uint8_t rows[16] = {};
};

// A's rows as bf16, k padded with zeros to kp, rows padded with zeros to a multiple of 16.
__attribute__((target("avx512f,avx512bw,avx512bf16"))) void PackRows(const float* const* rows, uint32_t m,
                                                                       uint32_t k, uint32_t kp, uint32_t mp,
                                                                       uint16_t* out) {
  for (uint32_t i = 0; i < mp; ++i) {
    uint16_t* o = out + size_t{i} * kp;
    if (i >= m) {
      std::memset(o, 0, size_t{kp} * 2);
      continue;
    }
    const float* a = rows[i];
    for (uint32_t j = 0; j < kp; j += 32) {
      const uint32_t left = j < k ? k - j : 0;
      const __mmask16 lo_mask = left >= 16 ? 0xffff : __mmask16((1u << left) - 1);
      const __mmask16 hi_mask = left >= 32 ? 0xffff : left > 16 ? __mmask16((1u << (left - 16)) - 1) : 0;
      const __m512 lo = _mm512_maskz_loadu_ps(lo_mask, a + j);
      const __m512 hi = _mm512_maskz_loadu_ps(hi_mask, a + j + 16);
      _mm512_storeu_si512(o + j, (__m512i)_mm512_cvtne2ps_pbh(hi, lo));
    }
  }
}

__attribute__((target("amx-tile,amx-bf16"))) void Tiles(const uint16_t* A, uint32_t mp, uint32_t kp,
                                                          const uint16_t* B, uint32_t np, float* C) {
  TileConfig cfg;
  for (int t = 0; t < 8; ++t) {
    cfg.rows[t] = 16;
    cfg.colsb[t] = 64;
  }
  _tile_loadconfig(&cfg);
  const size_t nblocks = np / 16, a_stride = size_t{kp} * 2, c_stride = size_t{np} * 4;
  for (uint32_t i = 0; i < mp; i += 32) {
    const bool two_m = mp - i >= 32;
    for (uint32_t j = 0; j < np; j += 32) {
      const bool two_n = np - j >= 32;
      _tile_zero(0);
      _tile_zero(1);
      _tile_zero(2);
      _tile_zero(3);
      for (uint32_t kk = 0; kk < kp; kk += 32) {
        const uint16_t* b = B + (size_t{kk / 32} * nblocks + j / 16) * 16 * 32;
        _tile_loadd(4, A + size_t{i} * kp + kk, a_stride);
        _tile_loadd(6, b, 64);
        _tile_dpbf16ps(0, 4, 6);
        if (two_n) {
          _tile_loadd(7, b + 16 * 32, 64);
          _tile_dpbf16ps(1, 4, 7);
        }
        if (two_m) {
          _tile_loadd(5, A + size_t{i + 16} * kp + kk, a_stride);
          _tile_dpbf16ps(2, 5, 6);
          if (two_n) _tile_dpbf16ps(3, 5, 7);
        }
      }
      float* c = C + size_t{i} * np + j;
      _tile_stored(0, c, c_stride);
      if (two_n) _tile_stored(1, c + 16, c_stride);
      if (two_m) {
        _tile_stored(2, c + 16 * np, c_stride);
        if (two_n) _tile_stored(3, c + 16 * np + 16, c_stride);
      }
    }
  }
  _tile_release();  // a thread holding no tile state switches as cheaply as before
}

// The tiles' product of m rows into a thread-local [mp, np] buffer, returned.
const float* Product(const float* const* rows, uint32_t m, const Bf16Weights& B) {
  if (!AmxBf16Available()) std::abort();
  thread_local std::vector<uint16_t> a;
  thread_local std::vector<float> c;
  const uint32_t mp = RoundUp(m, 16);
  if (a.size() < size_t{mp} * B.kp) a.resize(size_t{mp} * B.kp);
  if (c.size() < size_t{mp} * B.np) c.resize(size_t{mp} * B.np);
  PackRows(rows, m, B.k, B.kp, mp, a.data());
  Tiles(a.data(), mp, B.kp, B.data.data(), B.np, c.data());
  return c.data();
}
}  // namespace

void GemmBf16ScatterAdd(const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                        uint32_t ldc) {
  if (m == 0) return;
  const float* t = Product(rows, m, B);
  for (uint32_t i = 0; i < m; ++i) {
    float* y = C + size_t{dst[i]} * ldc;
    const float* p = t + size_t{i} * B.np;
    for (uint32_t j = 0; j < B.n; ++j) y[j] += p[j];
  }
}

#else
void GemmBf16ScatterAdd(const float* const*, const uint32_t*, uint32_t, const Bf16Weights&, float*, uint32_t) {
  std::abort();
}
#endif

}  // namespace pomona
