// The fp32 register-tile GEMM (fp32_gemm.h). Per k, one load of each of the NB blocks' 16
// columns and, per row, one broadcast of A's element and NB FMAs; MR * NB + NB + 1 <= 32 zmm
// registers. The sums are added to their output rows once, from the registers (masked past n).
#include "kernels/cpu/fp32_gemm.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "kernels/cpu/register_tiles.h"
#include "runtime/cpu_features.h"

#ifdef POMONA_REGISTER_TILES
#define POMONA_AVX512F 1
#define POMONA_AVX512F_TARGET __attribute__((target("avx512f")))
#endif

namespace pomona {

namespace {
constexpr uint32_t kGroup = 64;  // columns a group: 4 blocks of 16
uint32_t Width(uint32_t n, uint32_t col0) { return (std::min(kGroup, n - col0) + 15) / 16 * 16; }
}  // namespace

Fp32Weights Fp32Weights::Pack(const float* B, uint32_t k, uint32_t n) {
  Fp32Weights w;
  w.k = k;
  w.n = n;
  const uint32_t groups = (n + kGroup - 1) / kGroup;
  w.data.assign(size_t{groups} * k * kGroup, 0.f);
  for (uint32_t g = 0; g < groups; ++g) {
    const uint32_t col0 = g * kGroup, width = Width(n, col0);
    float* out = w.data.data() + size_t{g} * k * kGroup;
    for (uint32_t kk = 0; kk < k; ++kk)
      for (uint32_t c = col0; c < std::min(n, col0 + kGroup); ++c) out[size_t{kk} * width + (c - col0)] = B[size_t{kk} * n + c];
  }
  return w;
}

bool Fp32TilesAvailable() { return Avx512BwAvailable(); }

bool Fp32TilesWanted() {
  static const bool wanted = [] {
    const char* g = std::getenv("POMONA_GEMM");
    return Fp32TilesAvailable() && !(g && (std::strcmp(g, "blas") == 0 || std::strcmp(g, "eigen") == 0));
  }();
  return wanted;
}

#ifdef POMONA_AVX512F

namespace {

struct Panel {
  const float* const* rows;
  const uint32_t* dst;
  const float* b;  // the group's k rows of `width` floats
  uint32_t k, width;
  float* c;
  uint32_t ldc, col0, n;
};

template <int MR, int NB>
struct Tile {
  POMONA_AVX512F_TARGET static void Run(const Panel& p) {
    __m512 acc[MR][NB];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
      for (int j = 0; j < NB; ++j) acc[r][j] = _mm512_setzero_ps();
    const float* a[MR];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) a[r] = p.rows[r];
    const float* b = p.b;
    for (uint32_t kk = 0; kk < p.k; ++kk, b += p.width) {
      __m512 bv[NB];
#pragma GCC unroll 4
      for (int j = 0; j < NB; ++j) bv[j] = _mm512_loadu_ps(b + 16 * j);
#pragma GCC unroll 16
      for (int r = 0; r < MR; ++r) {
        const __m512 av = _mm512_set1_ps(a[r][kk]);
#pragma GCC unroll 4
        for (int j = 0; j < NB; ++j) acc[r][j] = _mm512_fmadd_ps(av, bv[j], acc[r][j]);
      }
    }
    cpu::AddTileToRows<MR, NB>(acc, p.c, p.dst, p.ldc, p.col0, p.n);
  }
};

using Tiles = cpu::TileTable<Panel, Tile>;

}  // namespace

// Blocks of 96 rows outside (a block's A, 96 KiB at k 256, stays in L2 across the column
// groups; a caller's whole range of rows would stream from memory once a group), column groups
// inside them, row tiles innermost: a group's panel (k x 64 floats, 64 KiB at k 256) stays in
// L2 while the block's rows pass it.
void GemmFp32ScatterAdd(const float* const* rows, const uint32_t* dst, uint32_t m, const Fp32Weights& B, float* C,
                        uint32_t ldc) {
  if (m == 0 || B.n == 0) return;
  constexpr uint32_t kRowBlock = 96;
  Panel p{.k = B.k, .c = C, .ldc = ldc, .n = B.n};
  for (uint32_t i0 = 0; i0 < m; i0 += kRowBlock) {
    const uint32_t i1 = std::min(m, i0 + kRowBlock);
    for (uint32_t col0 = 0; col0 < B.n; col0 += kGroup) {
      p.width = Width(B.n, col0);
      p.b = B.data.data() + size_t{col0 / kGroup} * B.k * kGroup;
      p.col0 = col0;
      const uint32_t nb = p.width / 16, mr = uint32_t(cpu::kTileRows[nb]);
      for (uint32_t i = i0; i < i1; i += mr) {
        p.rows = rows + i;
        p.dst = dst + i;
        Tiles::Get(nb, std::min(mr, i1 - i))(p);
      }
    }
  }
}

#else
void GemmFp32ScatterAdd(const float* const*, const uint32_t*, uint32_t, const Fp32Weights&, float*, uint32_t) {
  std::abort();
}
#endif

}  // namespace pomona
