// The bf16 GEMM on AMX tiles: 8 registers of 16 rows x 64 bytes. Each 32 x 32 block of C takes
// four fp32 tiles (0-3), two of A (4, 5: 16 rows x 32 bf16) and two of B (6, 7: 16 pair-rows x 16
// columns), so every loaded tile feeds two TDPBF16PS (16 x 16 x 32 products each).
#include <cstdlib>
#include <cstring>
#include <vector>

#include "kernels/cpu/bf16_gemm_paths.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define POMONA_AMX 1
#endif

namespace pomona::bf16 {

#ifdef POMONA_AMX
namespace {

struct alignas(64) TileConfig {
  uint8_t palette = 1, start_row = 0, reserved[14] = {};
  uint16_t colsb[16] = {};
  uint8_t rows[16] = {};
};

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

// The tiles write a thread-local [mp, np] product (their stores take whole tiles), which is then
// added to its output rows.
void TilesToRows(const uint16_t* a, uint32_t mp, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                 uint32_t ldc) {
  thread_local std::vector<float> c;
  if (c.size() < size_t{mp} * B.np) c.resize(size_t{mp} * B.np);
  Tiles(a, mp, B.kp, B.data.data(), B.np, c.data());
  for (uint32_t i = 0; i < m; ++i) {
    float* y = C + size_t{dst[i]} * ldc;
    const float* p = c.data() + size_t{i} * B.np;
    for (uint32_t j = 0; j < B.n; ++j) y[j] += p[j];
  }
}

}  // namespace

void ScatterAddAmx(const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                   uint32_t ldc) {
  thread_local std::vector<uint16_t> a;
  const uint32_t mp = (m + 15) / 16 * 16;
  if (a.size() < size_t{mp} * B.kp) a.resize(size_t{mp} * B.kp);
  PackRows(rows, m, B.k, B.kp, mp, a.data());
  TilesToRows(a.data(), mp, dst, m, B, C, ldc);
}

// Rows already in bf16 are copied into the tiles' panel.
void ScatterAddRowsAmx(const uint16_t* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                       uint32_t ldc) {
  thread_local std::vector<uint16_t> a;
  const uint32_t mp = (m + 15) / 16 * 16;
  if (a.size() < size_t{mp} * B.kp) a.resize(size_t{mp} * B.kp);
  for (uint32_t i = 0; i < m; ++i) std::memcpy(a.data() + size_t{i} * B.kp, rows[i], size_t{B.kp} * 2);
  std::memset(a.data() + size_t{m} * B.kp, 0, size_t{mp - m} * B.kp * 2);
  TilesToRows(a.data(), mp, dst, m, B, C, ldc);
}

#else
void ScatterAddAmx(const float* const*, const uint32_t*, uint32_t, const Bf16Weights&, float*, uint32_t) {
  std::abort();
}
void ScatterAddRowsAmx(const uint16_t* const*, const uint32_t*, uint32_t, const Bf16Weights&, float*, uint32_t) {
  std::abort();
}
#endif

}  // namespace pomona::bf16
