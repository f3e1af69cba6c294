// Bilateral on the native CPU backend: the reference's rule with the caller's colour tables,
// bands of rows of every image across the thread pool. The interior of each row is filtered
// tap by tap over the whole row, 8 pixels at a time with AVX2 (the LUT reads as gathers; GCC
// leaves the plain loop scalar: its validity tests are float comparisons, which it will not
// turn into selects under -ftrapping-math); per pixel the taps are summed in the reference's
// order with the same arithmetic, so the result is the reference's bit for bit (the tests check
// it). Border pixels take the reference.
#include <algorithm>
#include <cmath>
#include <vector>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "kernels/stereo/bilateral.h"
#include "runtime/thread_pool.h"

namespace pomona {
namespace {

#if defined(__AVX2__)
// One tap over the pixels of a run, 8 at a time: the scalar loop's arithmetic lane by lane, in the
// same expressions (so the compiler contracts them alike), the LUT read by two gathers. Returns
// where the scalar loop takes over (the last n % 8 pixels).
int TapVectors(const float* r, const float* c, int n, float tw, const float* lut, float scale, float* S, float* W) {
  const __m256 zero = _mm256_setzero_ps(), big = _mm256_set1_ps(1e30f), sc = _mm256_set1_ps(scale);
  const __m256 cap = _mm256_set1_ps(2.f * Bilateral::kBins), twv = _mm256_set1_ps(tw);
  const __m256 sign = _mm256_set1_ps(-0.f);
  const __m256i bins = _mm256_set1_epi32(Bilateral::kBins);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 v = _mm256_loadu_ps(r + i), cc = _mm256_loadu_ps(c + i);
    const __m256 cok = _mm256_and_ps(_mm256_cmp_ps(cc, zero, _CMP_GT_OQ), _mm256_cmp_ps(cc, big, _CMP_LT_OQ));
    const __m256 v0 = _mm256_and_ps(cok, cc);
    const __m256 ok = _mm256_and_ps(_mm256_cmp_ps(v, zero, _CMP_GT_OQ), _mm256_cmp_ps(v, big, _CMP_LT_OQ));
    __m256 a = _mm256_mul_ps(_mm256_andnot_ps(sign, _mm256_sub_ps(_mm256_blendv_ps(v0, v, ok), v0)), sc);
    a = _mm256_min_ps(a, cap);  // a < cap ? a : cap
    const __m256i idx = _mm256_min_epi32(_mm256_cvttps_epi32(a), bins);
    const __m256 frac = _mm256_sub_ps(a, _mm256_cvtepi32_ps(idx));
    const __m256 l0 = _mm256_i32gather_ps(lut, idx, 4), l1 = _mm256_i32gather_ps(lut + 1, idx, 4);
    const __m256 wgt = _mm256_mul_ps(twv, _mm256_add_ps(l0, _mm256_mul_ps(frac, _mm256_sub_ps(l1, l0))));
    _mm256_storeu_ps(W + i, _mm256_add_ps(_mm256_loadu_ps(W + i), _mm256_and_ps(ok, wgt)));
    _mm256_storeu_ps(S + i, _mm256_add_ps(_mm256_loadu_ps(S + i), _mm256_and_ps(ok, _mm256_mul_ps(v, wgt))));
  }
  return i;
}
#endif

void FilterRunInterior(const float* src, float* dst, int w, int y, int x0, int x1, const std::vector<Bilateral::Tap>& taps,
                       const float* lut, float scale, std::vector<float>& sum, std::vector<float>& wsum) {
  const int n = x1 - x0;
  sum.assign(size_t(n), 0.f);
  wsum.assign(size_t(n), 0.f);
  const float* c = src + size_t(y) * w + x0;
  float* S = sum.data();
  float* W = wsum.data();
  for (const auto& t : taps) {
    const float* r = src + size_t(y + t.dy) * w + x0 + t.dx;
    const float tw = t.w;
#if defined(__AVX2__)
    int i = TapVectors(r, c, n, tw, lut, scale, S, W);
#else
    int i = 0;
#endif
    for (; i < n; ++i) {
      // An invalid centre's output is 0 whatever is summed here: 0 stands in for it so that
      // no NaN reaches the LUT index (NaN fails both comparisons of the validity test).
      const float v = r[i], v0 = c[i] > 0.f && c[i] < 1e30f ? c[i] : 0.f;
      const bool ok = v > 0.f && v < 1e30f;
      float a = std::fabs((ok ? v : v0) - v0) * scale;
      a = a < 2.f * Bilateral::kBins ? a : 2.f * Bilateral::kBins;
      const int idx = std::min(int(a), Bilateral::kBins);
      const float frac = a - float(idx);
      const float wgt = tw * (lut[idx] + frac * (lut[idx + 1] - lut[idx]));
      W[i] += ok ? wgt : 0.f;
      S[i] += ok ? v * wgt : 0.f;
    }
  }
  for (int i = 0; i < n; ++i) {
    const float v0 = c[i];
    dst[size_t(y) * w + x0 + i] = !ValidDisparity(v0) ? 0.f : (scale < 0 ? v0 : (S[i] + v0) / (W[i] + 1.f));
  }
}

// Pixels [x0, x1) of row y, run by run of valid centres: an invalid centre is written 0 without
// summing its window (the refinement's regions hold wide invalid stretches).
void FilterRowInterior(const float* src, float* dst, int w, int y, int x0, int x1, const std::vector<Bilateral::Tap>& taps,
                       const float* lut, float scale, std::vector<float>& sum, std::vector<float>& wsum) {
  const float* c = src + size_t(y) * w;
  float* d = dst + size_t(y) * w;
  for (int x = x0; x < x1;) {
    if (!ValidDisparity(c[x])) {
      d[x++] = 0.f;
      continue;
    }
    int e = x + 1;
    while (e < x1 && ValidDisparity(c[e])) ++e;
    FilterRunInterior(src, dst, w, y, x, e, taps, lut, scale, sum, wsum);
    x = e;
  }
}

}  // namespace

Status Bilateral::RecordNative(Stream& s, const Buffer& src, const Buffer& lut, const Buffer& scale, Buffer& dst,
                               uint32_t w, uint32_t h, uint32_t count) const {
  const float* S = HostPtr<const float>(src);
  const float* L = HostPtr<const float>(lut);
  const float* Sc = HostPtr<const float>(scale);
  float* D = HostPtr<float>(dst);
  ThreadPool& pool = ctx_->pool();
  const int r = radius_;
  s.Host([=, &pool, taps = Taps()] {
    constexpr uint32_t kBand = 16;  // rows per task
    const uint32_t bands = (h + kBand - 1) / kBand;
    const uint64_t plane = uint64_t(w) * h;
    pool.ParallelFor(uint64_t{count} * bands, 1, [&](uint64_t t0, uint64_t t1) {
      std::vector<float> sum, wsum;
      for (uint64_t t = t0; t < t1; ++t) {
        const uint64_t img = t / bands;
        const int y0 = int((t % bands) * kBand), y1 = std::min<int>(int(h), y0 + int(kBand));
        const float* Si = S + img * plane;
        float* Di = D + img * plane;
        const float* Li = L + img * kLutStride;
        for (int y = y0; y < y1; ++y) {
          if (y < r || y >= int(h) - r || int(w) <= 2 * r || Sc[img] < 0) {
            FilterRows(Si, Di, int(w), int(h), y, y + 1, taps, Li, Sc[img]);
            continue;
          }
          FilterRowInterior(Si, Di, int(w), y, r, int(w) - r, taps, Li, Sc[img], sum, wsum);
          // The first and last r pixels reflect at the border: the reference, pixel by pixel.
          FilterSpan(Si, Di, int(w), int(h), y, 0, r, taps, Li, Sc[img]);
          FilterSpan(Si, Di, int(w), int(h), y, int(w) - r, int(w), taps, Li, Sc[img]);
        }
      }
    });
  }, "bilateral");
  return {};
}

}  // namespace pomona
