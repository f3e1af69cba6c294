// census_sgm on the CPU: the definitions of kernels/stereo/census_sgm.h one row at a time,
// SIMD across disparities. Included once per instruction set by a file that defines
// POMONA_SGM_NS (its namespace) and POMONA_SGM_LANES (uint16 lanes a vector: 16 for AVX2,
// 32 for AVX-512BW) under the matching target.
//
// Per row: the census cost of every pixel and disparity (a pixel's D costs contiguous, the
// right row's codes read reversed so that x - k runs forward); the right->left path over the
// row; then one left->right sweep that steps the other four paths (top->bottom and the
// diagonals from the previous row's, left->right from the previous pixel's), sums the five and
// selects the disparity. A path entering the image steps from a zero block with m = 0, which
// gives L = C. Disparities are padded to whole vectors with cost kBig (never the minimum, and
// five of them still fit uint16), with kBig guards either side for the k +- 1 neighbours.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "kernels/stereo/census_sgm.h"

#if defined(__x86_64__) && defined(__AVX2__)
#include <immintrin.h>
#define POMONA_SGM_X86 1
#endif

namespace pomona::POMONA_SGM_NS {

constexpr int kLanes = POMONA_SGM_LANES;
typedef uint16_t V __attribute__((vector_size(kLanes * 2)));
constexpr uint16_t kBig = 0x1fff;

inline V Load(const uint16_t* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void Store(uint16_t* p, V v) { std::memcpy(p, &v, sizeof v); }
inline V Min(V a, V b) { return a < b ? a : b; }
inline V Splat(uint16_t x) { return V{} + x; }

inline uint16_t HorizontalMin(V v) {
#ifdef POMONA_SGM_X86
  __m128i m;
  if constexpr (kLanes == 32) {
    __m256i lo, hi;
    std::memcpy(&lo, &v, 32);
    std::memcpy(&hi, reinterpret_cast<const char*>(&v) + 32, 32);
    const __m256i a = _mm256_min_epu16(lo, hi);
    m = _mm_min_epu16(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
  } else {
    __m256i a;
    std::memcpy(&a, &v, 32);
    m = _mm_min_epu16(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
  }
  return uint16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(m)));
#else
  uint16_t m = v[0];
  for (int i = 1; i < kLanes; ++i) m = std::min<uint16_t>(m, v[i]);
  return m;
#endif
}

// 9x7 centre-symmetric census of a w x h image (CensusSgm::Census), 32 pixels at a time on
// a copy bordered by replication (clamped coordinates).
inline void CensusRows(const uint8_t* img, uint32_t w, uint32_t h, uint32_t* codes, std::vector<uint8_t>& pad) {
#ifdef POMONA_SGM_X86
  const int W = int(w), H = int(h), PW = W + 8 + 32;
  pad.resize(size_t(PW) * (H + 6));
  for (int y = -3; y < H + 3; ++y) {
    const uint8_t* src = img + size_t(std::clamp(y, 0, H - 1)) * W;
    uint8_t* dst = pad.data() + size_t(y + 3) * PW;
    for (int x = -4; x < W + 36; ++x) dst[x + 4] = src[std::clamp(x, 0, W - 1)];
  }
  static_assert(CensusSgm::kWindowRows == 3, "the bordered copy holds 3 rows and 4 columns either side");
  static constexpr auto kOffsets = CensusSgm::Offsets();
  const __m256i flip = _mm256_set1_epi8(char(0x80));
  alignas(32) uint32_t tmp[32];
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; x += 32) {
      __m256i group[4] = {_mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256(),
                          _mm256_setzero_si256()};
      int bit = 0;
      for (const auto& [dx, dy] : kOffsets) {
        const uint8_t* a = pad.data() + size_t(y + 3 + dy) * PW + (x + 4 + dx);
        const uint8_t* b = pad.data() + size_t(y + 3 - dy) * PW + (x + 4 - dx);
        const __m256i va = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(a)), flip);
        const __m256i vb = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(b)), flip);
        const __m256i gt = _mm256_cmpgt_epi8(va, vb);
        group[bit / 8] = _mm256_or_si256(group[bit / 8], _mm256_and_si256(gt, _mm256_set1_epi8(char(1 << (bit % 8)))));
        ++bit;
      }
      // Bytes of 4 groups -> 32-bit codes, pixels back in order.
      const __m256i t0 = _mm256_unpacklo_epi8(group[0], group[1]), t1 = _mm256_unpackhi_epi8(group[0], group[1]);
      const __m256i t2 = _mm256_unpacklo_epi8(group[2], group[3]), t3 = _mm256_unpackhi_epi8(group[2], group[3]);
      const __m256i c0 = _mm256_unpacklo_epi16(t0, t2), c1 = _mm256_unpackhi_epi16(t0, t2);
      const __m256i c2 = _mm256_unpacklo_epi16(t1, t3), c3 = _mm256_unpackhi_epi16(t1, t3);
      __m256i* o = reinterpret_cast<__m256i*>(tmp);
      _mm256_store_si256(o + 0, _mm256_permute2x128_si256(c0, c1, 0x20));
      _mm256_store_si256(o + 1, _mm256_permute2x128_si256(c2, c3, 0x20));
      _mm256_store_si256(o + 2, _mm256_permute2x128_si256(c0, c1, 0x31));
      _mm256_store_si256(o + 3, _mm256_permute2x128_si256(c2, c3, 0x31));
      std::memcpy(codes + size_t(y) * W + x, tmp, size_t(std::min(32, W - x)) * 4);
    }
#else
  CensusSgm::Census(img, w, h, codes);
#endif
}

// costs[k] = popcount(code ^ rev[k]) + min(|i - rev_i[k]|, cap) / 4 for k < n (a multiple of 16).
inline void Hamming(uint32_t code, const uint32_t* rev, uint16_t i, const uint16_t* rev_i, uint16_t cap, int n,
                    uint16_t* costs) {
#ifdef POMONA_SGM_X86
  const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2,
                                       3, 2, 3, 3, 4);
  const __m256i low = _mm256_set1_epi8(0x0f), ones8 = _mm256_set1_epi8(1), ones16 = _mm256_set1_epi16(1);
  const __m256i c = _mm256_set1_epi32(int(code));
  auto count = [&](const uint32_t* p) {
    const __m256i v = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)), c);
    const __m256i b = _mm256_add_epi8(_mm256_shuffle_epi8(lut, _mm256_and_si256(v, low)),
                                      _mm256_shuffle_epi8(lut, _mm256_and_si256(_mm256_srli_epi16(v, 4), low)));
    return _mm256_madd_epi16(_mm256_maddubs_epi16(b, ones8), ones16);
  };
  const __m256i vi = _mm256_set1_epi16(short(i)), vcap = _mm256_set1_epi16(short(cap));
  for (int k = 0; k < n; k += 16) {
    const __m256i packed = _mm256_permute4x64_epi64(_mm256_packus_epi32(count(rev + k), count(rev + k + 8)), 0xd8);
    const __m256i r = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rev_i + k));
    const __m256i ad = _mm256_sub_epi16(_mm256_max_epu16(vi, r), _mm256_min_epu16(vi, r));
    const __m256i cost = _mm256_add_epi16(packed, _mm256_srli_epi16(_mm256_min_epu16(ad, vcap), 2));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(costs + k), cost);
  }
#else
  for (int k = 0; k < n; ++k) {
    const int ad = std::abs(int(i) - int(rev_i[k]));
    costs[k] = uint16_t(__builtin_popcount(code ^ rev[k]) + std::min(ad, int(cap)) / 4);
  }
#endif
}

// Its buffers are kept from problem to problem (one per thread: ComputeRows), so a capture
// after the first allocates nothing.
class RowSgm {
 public:
  void Reset(const SgmProblem& pr, const SgmParams& params) {
    pr_ = pr, par_ = params, W = int(pr.w), D = int(pr.disparities);
    Dp = (D + kLanes - 1) / kLanes * kLanes, P = Dp + 2 * kLanes, nv = Dp / kLanes;
    for (auto* v : {&cost_, &rl_, &tb_[0], &tb_[1], &tl_[0], &tl_[1], &tr_[0], &tr_[1]}) v->assign(size_t(W) * P, kBig);
    for (auto* v : {&mrl_, &mtb_[0], &mtb_[1], &mtl_[0], &mtl_[1], &mtr_[0], &mtr_[1]}) v->assign(W, 0);
    zero_.assign(P, 0);
    lr_[0].assign(P, kBig), lr_[1].assign(P, kBig);
    sum_.assign(Dp + 16, 0xffff);
    rev_.assign(size_t(W) + Dp + 16, 0);
    rev_i_.assign(size_t(W) + Dp + 16, 0);
    right_.assign(size_t(W) + Dp + 16, ~0u);
    for (int d = 0; d < 256; ++d) p2_[d] = uint16_t(CensusSgm::P2At(par_, d, 0));
  }

  // One strip: its rows' disparities of the left view into out_left, of the right into out_right.
  void Strip(const uint32_t* cl, const uint32_t* cr, const uint8_t* il, const uint8_t* ir, const SgmStrip& st,
             float* out_left, float* out_right) {
    const int end = int(st.first + st.rows);
    for (int y = int(st.warm); y < end; ++y) {
      const bool enter = y == int(st.warm), out = y >= int(st.first);
      CostRow(cl + size_t(y) * W, cr + size_t(y) * W, il + size_t(y) * W, ir + size_t(y) * W);
      const uint8_t* I = il + size_t(y) * W;
      const uint8_t* Iu = enter ? I : I - W;  // the row above (unused where the paths enter)
      if (out) RightToLeft(I), std::fill(right_.begin(), right_.end(), ~0u);
      const int c = y & 1, p = c ^ 1;
      int lrc = 0;
      float* row_out = out_left + size_t(y) * W;
      for (int x = 0; x < W; ++x) {
        const uint16_t* C = Data(cost_, x);
        const uint16_t* tbp = enter ? zero_.data() + kLanes : Data(tb_[p], x);
        const uint16_t* tlp = enter || x == 0 ? zero_.data() + kLanes : Data(tl_[p], x - 1);
        const uint16_t* trp = enter || x == W - 1 ? zero_.data() + kLanes : Data(tr_[p], x + 1);
        const uint16_t* lrp = x == 0 ? zero_.data() + kLanes : lr_[lrc].data() + kLanes;
        const V mtb = Splat(enter ? 0 : mtb_[p][x]), mtl = Splat(enter || x == 0 ? 0 : mtl_[p][x - 1]);
        const V mtr = Splat(enter || x == W - 1 ? 0 : mtr_[p][x + 1]), mlr = Splat(x == 0 ? 0 : mlr_);
        const V p2tb = Splat(P2(I[x], Iu[x])), p2tl = Splat(P2(I[x], Iu[std::max(x - 1, 0)]));
        const V p2tr = Splat(P2(I[x], Iu[std::min(x + 1, W - 1)])), p2lr = Splat(P2(I[x], I[std::max(x - 1, 0)]));
        uint16_t* tbo = Data(tb_[c], x);
        uint16_t* tlo = Data(tl_[c], x);
        uint16_t* tro = Data(tr_[c], x);
        uint16_t* lro = lr_[lrc ^ 1].data() + kLanes;
        const uint16_t* rl = Data(rl_, x);
        V min_tb = Splat(0xffff), min_tl = min_tb, min_tr = min_tb, min_lr = min_tb, min_s = min_tb;
        for (int v = 0; v < nv; ++v) {
          const int o = v * kLanes;
          const V cv = Load(C + o);
          const V tb = StepV(cv, tbp + o, mtb, p2tb), tl = StepV(cv, tlp + o, mtl, p2tl), tr = StepV(cv, trp + o, mtr, p2tr);
          Store(tbo + o, tb), Store(tlo + o, tl), Store(tro + o, tr);
          min_tb = Min(min_tb, tb), min_tl = Min(min_tl, tl), min_tr = Min(min_tr, tr);
          if (out) {
            const V lr = StepV(cv, lrp + o, mlr, p2lr);
            Store(lro + o, lr);
            min_lr = Min(min_lr, lr);
            const V s = lr + tb + tl + tr + Load(rl + o);
            Store(sum_.data() + o, s);
            min_s = Min(min_s, s);
          }
        }
        mtb_[c][x] = HorizontalMin(min_tb), mtl_[c][x] = HorizontalMin(min_tl), mtr_[c][x] = HorizontalMin(min_tr);
        if (!out) continue;
        mlr_ = HorizontalMin(min_lr);
        lrc ^= 1;
        RightView(x);
        row_out[x] = x >= D - 1 ? Select(HorizontalMin(min_s)) : 0.f;
      }
      if (!out) continue;
      float* right_out = out_right + size_t(y) * W;
      for (int xr = 0; xr < W; ++xr) right_out[xr] = float(right_[W - 1 - xr] & 0xffffu) + pr_.min_disparity;
    }
  }

 private:
  uint16_t* Data(std::vector<uint16_t>& row, int x) { return row.data() + size_t(x) * P + kLanes; }

  V StepV(V c, const uint16_t* lp, V m, V p2) const {
    const V a = Load(lp), nb = Min(Load(lp - 1), Load(lp + 1)) + Splat(uint16_t(par_.p1));
    return c + Min(Min(a, nb), m + p2) - m;
  }
  uint16_t P2(int a, int b) const { return p2_[a > b ? a - b : b - a]; }

  void CostRow(const uint32_t* cl, const uint32_t* cr, const uint8_t* il, const uint8_t* ir) {
    for (int j = 0; j < W; ++j) rev_[j] = cr[W - 1 - j], rev_i_[j] = ir[W - 1 - j];
    const uint16_t cap = uint16_t(par_.ad_cap), max_cost = uint16_t(CensusSgm::MaxCost(par_));
    for (int x = 0; x < W; ++x) {
      uint16_t* c = Data(cost_, x);
      Hamming(cl[x], rev_.data() + (W - 1 - x), il[x], rev_i_.data() + (W - 1 - x), cap, Dp, c);
      for (int k = x + 1; k < D; ++k) c[k] = max_cost;
      for (int k = D; k < Dp; ++k) c[k] = kBig;
    }
  }

  void RightToLeft(const uint8_t* I) {
    for (int x = W - 1; x >= 0; --x) {
      const bool enter = x == W - 1;
      const uint16_t* lp = enter ? zero_.data() + kLanes : Data(rl_, x + 1);
      const V m = Splat(enter ? 0 : mrl_[x + 1]), p2 = Splat(P2(I[x], I[std::min(x + 1, W - 1)]));
      const uint16_t* C = Data(cost_, x);
      uint16_t* o = Data(rl_, x);
      V mn = Splat(0xffff);
      for (int v = 0; v < nv; ++v) {
        const V l = StepV(Load(C + v * kLanes), lp + v * kLanes, m, p2);
        Store(o + v * kLanes, l);
        mn = Min(mn, l);
      }
      mrl_[x] = HorizontalMin(mn);
    }
  }

  // Right pixel x - k's least (S(x, k) << 16 | k) so far, k < D; right_ is kept reversed
  // (right pixel x_r at W - 1 - x_r) so that pixel x's lanes run forward.
  void RightView(int x) {
    uint32_t* r = right_.data() + (W - 1 - x);
    const uint16_t* s = sum_.data();
#ifdef POMONA_SGM_X86
    const __m256i step = _mm256_set1_epi32(8);
    __m256i k = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    for (int j = 0; j < D; j += 8) {
      const __m256i sv = _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(s + j)));
      const __m256i key = _mm256_or_si256(_mm256_slli_epi32(sv, 16), k);
      __m256i* rp = reinterpret_cast<__m256i*>(r + j);
      _mm256_storeu_si256(rp, _mm256_min_epu32(_mm256_loadu_si256(rp), key));
      k = _mm256_add_epi32(k, step);
    }
#else
    for (int j = 0; j < D; ++j) r[j] = std::min(r[j], uint32_t(s[j]) << 16 | uint32_t(j));
#endif
  }

  // The pixel's disparity from sum_ (min_s its least).
  float Select(uint16_t min_s) {
    const uint16_t* s = sum_.data();
    int best = 0;
#ifdef POMONA_SGM_X86
    const __m256i m = _mm256_set1_epi16(short(min_s));
    for (int k = 0;; k += 16) {
      const uint32_t eq = uint32_t(_mm256_movemask_epi8(
          _mm256_cmpeq_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k)), m)));
      if (eq) {
        best = k + __builtin_ctz(eq) / 2;
        break;
      }
    }
#else
    while (s[best] != min_s) ++best;
#endif
    const uint32_t a = 100 - par_.uniqueness, th = (uint32_t(min_s) * 100 + a - 1) / a;  // s < th <=> s * a < min * 100
    if (th > 0) {
#ifdef POMONA_SGM_X86
      const __m256i t = _mm256_set1_epi16(short(std::min<uint32_t>(th - 1, 0xffff)));
      for (int k = 0; k < D; k += 16) {
        const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k));
        uint32_t below = uint32_t(_mm256_movemask_epi8(_mm256_cmpeq_epi16(_mm256_min_epu16(v, t), v)));
        if (!below) continue;
        for (int j = std::max(best - 1, k); j <= std::min(best + 1, k + 15); ++j) below &= ~(3u << (2 * (j - k)));
        if (D - k < 16) below &= (1u << (2 * (D - k))) - 1;
        if (below) return 0.f;
      }
#else
      for (int k = 0; k < D; ++k)
        if (std::abs(k - best) > 1 && s[k] < th) return 0.f;
#endif
    }
    const int lo = best > 0 ? s[best - 1] : 0, hi = best + 1 < D ? s[best + 1] : 0;
    return CensusSgm::Disparity(best, lo, min_s, hi, D, pr_.min_disparity);
  }

  SgmProblem pr_;
  SgmParams par_;
  int W = 0, D = 0, Dp = 0, P = 0, nv = 0;
  std::vector<uint16_t> cost_, rl_, tb_[2], tl_[2], tr_[2], zero_, lr_[2], sum_;
  std::vector<uint16_t> mrl_, mtb_[2], mtl_[2], mtr_[2];
  uint16_t mlr_ = 0;
  std::vector<uint32_t> rev_;
  std::vector<uint16_t> rev_i_;
  std::vector<uint32_t> right_;
  uint16_t p2_[256] = {};  // P2At by intensity difference
};

// What a thread keeps from problem to problem, reached through one call (a thread_local in a
// shared library costs a __tls_get_addr wherever the compiler re-derives its address).
struct Scratch {
  std::vector<uint32_t> cl, cr;
  std::vector<uint8_t> pad;
  RowSgm rows;
};
[[gnu::noinline]] inline Scratch* ThreadScratch() {
  thread_local Scratch s;
  return &s;
}

// The whole problem on this instruction set (CensusSgm::Compute).
inline void ComputeRows(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right, const SgmProblem& pr,
                    const SgmParams& params) {
  const size_t n = size_t(pr.w) * pr.h;
  Scratch& s = *ThreadScratch();
  s.cl.resize(n), s.cr.resize(n);
  CensusRows(left, pr.w, pr.h, s.cl.data(), s.pad);
  CensusRows(right, pr.w, pr.h, s.cr.data(), s.pad);
  s.rows.Reset(pr, params);
  for (const SgmStrip& st : CensusSgm::Plan(pr, params))
    s.rows.Strip(s.cl.data(), s.cr.data(), left, right, st, out_left, out_right);
}

}  // namespace pomona::POMONA_SGM_NS
