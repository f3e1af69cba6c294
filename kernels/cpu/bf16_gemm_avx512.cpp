// The bf16 GEMM on AVX512-BF16: a register tile of MR rows x NB 16-column blocks of fp32 sums in
// zmm registers (MR * NB + NB + 1 <= 32). Per (k, k+1) pair of A's row, one broadcast of the pair
// and one VDPBF16PS per block (16 columns x 2 products), B's pair-row read straight from the
// tiles' packing. The sums are added to their output rows from the registers (masked past n).
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "kernels/cpu/bf16_gemm_paths.h"
#include "kernels/cpu/register_tiles.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define POMONA_AVX512_BF16 1
#define POMONA_AVX512_TARGET __attribute__((target("avx512f,avx512bw,avx512bf16")))
#endif

namespace pomona::bf16 {

#ifdef POMONA_AVX512_BF16

POMONA_AVX512_TARGET void PackRows(const float* const* rows, uint32_t m, uint32_t k, uint32_t kp, uint32_t mp,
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

namespace {

struct Panel {
  const uint16_t* const* a;  // MR rows of kp bf16
  uint32_t kp;
  const uint16_t* b;  // B's packing, at column block jb of k block 0
  size_t kblock_stride;  // uint16 from one k block to the next (nblocks * 512)
  const uint32_t* dst;
  float* c;
  uint32_t ldc, col0, n;  // the first column of block jb; the columns of C
};

template <int MR, int NB>
struct Tile {
  POMONA_AVX512_TARGET static void Run(const Panel& p) {
    __m512 acc[MR][NB];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
      for (int j = 0; j < NB; ++j) acc[r][j] = _mm512_setzero_ps();
    const uint16_t* a[MR];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) a[r] = p.a[r];
    for (uint32_t kb = 0; kb < p.kp / 32; ++kb) {
      const uint16_t* b = p.b + kb * p.kblock_stride;
#pragma GCC unroll 2
      for (int q = 0; q < 16; ++q) {
        __m512bh bv[NB];
#pragma GCC unroll 4
        for (int j = 0; j < NB; ++j) bv[j] = (__m512bh)_mm512_loadu_si512(b + j * 512 + q * 32);
#pragma GCC unroll 16
        for (int r = 0; r < MR; ++r) {
          int pair;
          std::memcpy(&pair, a[r] + kb * 32 + 2 * q, 4);
          const __m512bh av = (__m512bh)_mm512_set1_epi32(pair);
#pragma GCC unroll 4
          for (int j = 0; j < NB; ++j) acc[r][j] = _mm512_dpbf16_ps(acc[r][j], av, bv[j]);
        }
      }
    }
    cpu::AddTileToRows<MR, NB>(acc, p.c, p.dst, p.ldc, p.col0, p.n);
  }
};

using Tiles = cpu::TileTable<Panel, Tile>;

}  // namespace

void ToRowsAvx512(const float* A, uint64_t m, uint32_t k, uint32_t kp, uint16_t* out) {
  for (uint64_t i = 0; i < m; ++i) {
    const float* row = A + i * k;
    PackRows(&row, 1, k, kp, 1, out + i * kp);
  }
}

// Column groups of up to 4 blocks (64 columns) outside, row tiles inside: a group's B panel
// (kp / 2 pair-rows x 4 x 64 bytes, 32 KiB at k 256) stays in cache while the rows pass it.
void ScatterAddRowsAvx512(const uint16_t* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                          uint32_t ldc) {
  const uint32_t nblocks = B.np / 16;
  Panel p{.kp = B.kp, .kblock_stride = size_t{nblocks} * 512, .c = C, .ldc = ldc, .n = B.n};
  for (uint32_t jb = 0; jb < nblocks; jb += 4) {
    const uint32_t nb = std::min(4u, nblocks - jb);
    const uint32_t mr = uint32_t(cpu::kTileRows[nb]);
    p.b = B.data.data() + size_t{jb} * 512;
    p.col0 = jb * 16;
    for (uint32_t i = 0; i < m; i += mr) {
      p.a = rows + i;
      p.dst = dst + i;
      Tiles::Get(nb, std::min(mr, m - i))(p);
    }
  }
}

// fp32 rows go in blocks of 192 (a block's packed A, 96 KiB at k 256, stays in L2 across the
// column groups).
void ScatterAddAvx512(const float* const* rows, const uint32_t* dst, uint32_t m, const Bf16Weights& B, float* C,
                      uint32_t ldc) {
  constexpr uint32_t kRowBlock = 192;
  thread_local std::vector<uint16_t> a;
  thread_local std::vector<const uint16_t*> at;
  if (a.size() < size_t{kRowBlock} * B.kp) a.resize(size_t{kRowBlock} * B.kp);
  at.resize(kRowBlock);
  for (uint32_t i = 0; i < kRowBlock; ++i) at[i] = a.data() + size_t{i} * B.kp;
  for (uint32_t i0 = 0; i0 < m; i0 += kRowBlock) {
    const uint32_t mb = std::min(kRowBlock, m - i0);
    PackRows(rows + i0, mb, B.k, B.kp, mb, a.data());
    ScatterAddRowsAvx512(at.data(), dst + i0, mb, B, C, ldc);
  }
}

#else
void PackRows(const float* const*, uint32_t, uint32_t, uint32_t, uint32_t, uint16_t*) { std::abort(); }
void ScatterAddAvx512(const float* const*, const uint32_t*, uint32_t, const Bf16Weights&, float*, uint32_t) {
  std::abort();
}
void ScatterAddRowsAvx512(const uint16_t* const*, const uint32_t*, uint32_t, const Bf16Weights&, float*, uint32_t) {
  std::abort();
}
void ToRowsAvx512(const float*, uint64_t, uint32_t, uint32_t, uint16_t*) { std::abort(); }
#endif

}  // namespace pomona::bf16
