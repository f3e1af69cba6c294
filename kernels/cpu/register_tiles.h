// What the AVX-512 register-tile GEMMs share (fp32_gemm.cpp, bf16_gemm_avx512.cpp): the rows a
// tile holds for NB 16-column blocks, the table of a tile kernel's instantiations for every row
// count, and the masked add of a tile's sums into its output rows. Included only by files whose
// kernels carry an AVX-512 target; the rest of the library stays at the build's baseline ISA.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define POMONA_REGISTER_TILES 1
#endif

namespace pomona::cpu {

// Rows per tile for NB blocks: as many as the 32 zmm registers hold beside NB of B and one of A.
constexpr int kTileRows[5] = {0, 16, 12, 8, 6};

// Tile<MR, NB>::Run for NB = 1..4 and MR = 1..kTileRows[NB]: a remainder of rows takes one call.
template <typename Panel, template <int, int> class Tile>
class TileTable {
 public:
  using Fn = void (*)(const Panel&);
  static Fn Get(uint32_t nb, uint32_t rows) { return kTable[nb - 1][rows - 1]; }

 private:
  template <int NB, int... R>
  static constexpr std::array<Fn, 16> Row(std::integer_sequence<int, R...>) {
    return {&Tile<R + 1, NB>::Run...};
  }
  static constexpr std::array<std::array<Fn, 16>, 4> kTable = {
      Row<1>(std::make_integer_sequence<int, kTileRows[1]>{}), Row<2>(std::make_integer_sequence<int, kTileRows[2]>{}),
      Row<3>(std::make_integer_sequence<int, kTileRows[3]>{}), Row<4>(std::make_integer_sequence<int, kTileRows[4]>{})};
};

#ifdef POMONA_REGISTER_TILES
// acc[r][j] (row r, columns col0 + 16j ..) added to row dst[r] of C, masked past column n.
template <int MR, int NB>
__attribute__((target("avx512f"))) inline void AddTileToRows(const __m512 (&acc)[MR][NB], float* c,
                                                             const uint32_t* dst, uint32_t ldc, uint32_t col0,
                                                             uint32_t n) {
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
    float* y = c + size_t{dst[r]} * ldc + col0;
#pragma GCC unroll 4
    for (int j = 0; j < NB; ++j) {
      const uint32_t col = col0 + 16 * j;
      const __mmask16 mask = col + 16 <= n ? __mmask16(0xffff) : __mmask16((1u << (n - col)) - 1);
      _mm512_mask_storeu_ps(y + 16 * j, mask, _mm512_add_ps(_mm512_maskz_loadu_ps(mask, y + 16 * j), acc[r][j]));
    }
  }
}
#endif

}  // namespace pomona::cpu
