#include "kernels/cpu/present_neighbours.h"

#include <algorithm>

#include "kernels/sparse/coord_hash.h"
#include "runtime/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define POMONA_AVX512_LISTS 1
#define POMONA_AVX512F_TARGET __attribute__((target("avx512f")))
#endif

namespace pomona::cpu {

namespace {

uint32_t PresentScalar(const uint32_t* nb, uint32_t kv, uint32_t rows, uint32_t* src, uint32_t* dst) {
  uint32_t m = 0;
  for (uint32_t r = 0; r < rows; ++r) {  // an absent entry is written, then overwritten
    const uint32_t j = nb[uint64_t{r} * kv];
    src[m] = j;
    dst[m] = r;
    m += j != kEmpty;
  }
  return m;
}

#ifdef POMONA_AVX512_LISTS
// The register-form compress (a compress straight to memory is microcoded on AMD Zen 4) and a
// whole-register store.
POMONA_AVX512F_TARGET uint32_t PresentAvx512(const uint32_t* nb, uint32_t kv, uint32_t rows, uint32_t* src,
                                             uint32_t* dst) {
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i absent = _mm512_set1_epi32(int(kEmpty));
  __m512i idx = _mm512_mullo_epi32(lane, _mm512_set1_epi32(int(kv))), row = lane;
  const __m512i idx_step = _mm512_set1_epi32(int(16 * kv)), row_step = _mm512_set1_epi32(16);
  uint32_t m = 0;
  for (uint32_t r = 0; r < rows; r += 16) {
    const __mmask16 valid = rows - r >= 16 ? __mmask16(0xffff) : __mmask16((1u << (rows - r)) - 1);
    const __m512i j = _mm512_mask_i32gather_epi32(absent, valid, idx, nb, 4);
    const __mmask16 present = _mm512_cmpneq_epu32_mask(j, absent);
    _mm512_storeu_si512(src + m, _mm512_maskz_compress_epi32(present, j));
    _mm512_storeu_si512(dst + m, _mm512_maskz_compress_epi32(present, row));
    m += uint32_t(__builtin_popcount(present));
    idx = _mm512_add_epi32(idx, idx_step);
    row = _mm512_add_epi32(row, row_step);
  }
  return m;
}

POMONA_AVX512F_TARGET uint32_t RowsAvx512(const uint32_t* nbr, uint64_t count) {
  const __m512i one = _mm512_set1_epi32(1);
  __m512i top = _mm512_setzero_si512();
  uint64_t i = 0;
  for (; i + 16 <= count; i += 16)  // kEmpty + 1 wraps to 0
    top = _mm512_maskz_max_epu32(0xffff, top, _mm512_add_epi32(_mm512_loadu_si512(nbr + i), one));
  uint32_t lanes[16], rows = 0;  // (GCC 12's reduce and unmasked max read an undefined register)
  _mm512_storeu_si512(lanes, top);
  for (uint32_t v : lanes) rows = std::max(rows, v);
  for (; i < count; ++i) rows = std::max(rows, nbr[i] + 1);
  return rows;
}
#endif

}  // namespace

uint32_t PresentNeighbours(const uint32_t* nbr, uint32_t kv, uint32_t k, uint64_t o0, uint64_t o1, uint32_t* src,
                           uint32_t* dst) {
  const uint32_t* nb = nbr + o0 * kv + k;
  const auto rows = uint32_t(o1 - o0);
#ifdef POMONA_AVX512_LISTS
  if (Avx512BwAvailable()) return PresentAvx512(nb, kv, rows, src, dst);  // (probed once)
#endif
  return PresentScalar(nb, kv, rows, src, dst);
}

uint32_t PresentNeighboursPortable(const uint32_t* nbr, uint32_t kv, uint32_t k, uint64_t o0, uint64_t o1,
                                   uint32_t* src, uint32_t* dst) {
  return PresentScalar(nbr + o0 * kv + k, kv, uint32_t(o1 - o0), src, dst);
}

uint32_t RowsReferenced(const uint32_t* nbr, uint64_t count) {
#ifdef POMONA_AVX512_LISTS
  if (Avx512BwAvailable()) return RowsAvx512(nbr, count);
#endif
  uint32_t rows = 0;
  for (uint64_t i = 0; i < count; ++i) rows = std::max(rows, nbr[i] + 1);  // kEmpty + 1 wraps to 0
  return rows;
}

}  // namespace pomona::cpu
