// CensusSgm: semi-global matching (Hirschmueller 2008) on census costs, for the stereo front
// end's masks' band. Every step is integer arithmetic, so the Vulkan shaders, the native SIMD
// rows and the plain reference give the same disparities bit for bit.
//   census   9x7 centre-symmetric census: bit i = I(p + o_i) > I(p - o_i) over the 31 offsets
//            o = (dx, dy), |dx| <= 4, |dy| <= 3, after (0, 0) in (dy, dx) order; coordinates
//            clamped to the image.
//   cost     AD-census: C(x, y, k) = popcount(census_L(x, y) ^ census_R(x - k, y)) +
//            min(|I_L(x, y) - I_R(x - k, y)|, ad_cap) / 4 (integer division), and the largest
//            cost, 31 + ad_cap / 4, where x - k < 0.
//   paths    5 directions, as OpenCV's MODE_SGBM: left->right, right->left, top->bottom and the
//            two diagonals from the top; along each, L(p, k) = C(p, k) + min(L(p-r, k),
//            L(p-r, k+-1) + P1, min_j L(p-r, j) + P2') - min_j L(p-r, j), L = C where a path
//            enters the image, P2' = P2At(I(p), I(p-r)); S = the sum of the five.
//   select   k* = argmin S (the lowest on ties); invalid if x < D - 1 or if some k with
//            |k - k*| > 1 has S_k * (100 - uniqueness) < S_k* * 100; else the subpixel
//            disparity in 1/16 px, OpenCV's integer parabola: 16 k* + ((S_k*-1 - S_k*+1) * 16 +
//            den) / (2 den), den = max(S_k*-1 + S_k*+1 - 2 S_k*, 1), at 0 < k* < D - 1.
//   right    the right view's disparity at x_r: min_disparity + the k of least S(x_r + k, k) over
//            x_r + k < w (the lowest k on ties), integer px, the same sums seen from the right.
// Rows go in strips of at most kMaxStripBytes of path sums (the GPU's volume); each strip's
// vertical and diagonal paths start kWarmRows above it. The plan depends on the problem only,
// so every device gives the same result.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

struct SgmParams {
  uint32_t p1 = 4, p2 = 64;   // penalties for a 1-disparity step and for a larger jump (cost units)
  uint32_t uniqueness = 10;   // percent, 0..99
  uint32_t ad_cap = 32;       // the intensity term's cap, 0..64 (0: census alone)
  bool adaptive_p2 = true;    // P2 lowered across intensity edges (P2At)
  uint32_t strip_rows = 0;    // output rows per strip; 0: as many as kMaxStripBytes allows
};

// left, right: w x h bytes, row-major; the right image is shifted so that disparity index k of
// left pixel x is right pixel x - k. Disparities reported are min_disparity + k (+ subpixel).
struct SgmProblem {
  uint32_t w = 0, h = 0, disparities = 0;
  float min_disparity = 0.f;
};

struct SgmStrip {
  uint32_t warm = 0, first = 0, rows = 0;  // paths start at row `warm`; output rows [first, first + rows)
};

// The CPU paths of the native backend, fastest last.
enum class SgmIsa { kBaseline, kAvx512 };
bool SgmIsaAvailable(SgmIsa isa);
const char* ToString(SgmIsa isa);

class CensusSgm {
 public:
  static constexpr uint32_t kCensusBits = 31, kWarmRows = 32, kMaxDisparities = 1024;
  static constexpr int kWindowRows = 3;  // the census window's reach above and below a pixel
  // The census offsets (dx, dy) in bit order: |dx| <= 4, |dy| <= kWindowRows, after (0, 0).
  static constexpr std::array<std::array<int, 2>, kCensusBits> Offsets() {
    std::array<std::array<int, 2>, kCensusBits> o{};
    int i = 0;
    for (int dy = 0; dy <= kWindowRows; ++dy)
      for (int dx = -4; dx <= 4; ++dx)
        if (dy > 0 || dx > 0) o[i++] = {dx, dy};
    return o;
  }
  static constexpr uint64_t kMaxStripBytes = 96ull << 20;
  static Result<CensusSgm> Create(std::shared_ptr<Context> ctx, const SgmParams& params = {});

  // left, right: the images, 4 bytes a word (w * h bytes, padded); out_left, out_right: w * h
  // floats, the disparity (0 = invalid) of the left and of the right view.
  Status Record(Stream& s, const Buffer& left, const Buffer& right, Buffer& out_left, Buffer& out_right,
                const SgmProblem& pr) const;
  // The same on the host, on the fastest CPU path (or `isa`), on the calling thread.
  static Status Compute(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right,
                        const SgmProblem& pr, const SgmParams& params);
  static Status Compute(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right,
                        const SgmProblem& pr, const SgmParams& params, SgmIsa isa);
  // Plain scalar version of the definitions above (whole cost and path volumes).
  static void Reference(const uint8_t* left, const uint8_t* right, float* out_left, float* out_right,
                        const SgmProblem& pr, const SgmParams& params);

  static Status Check(const SgmProblem& pr, const SgmParams& params);
  static uint32_t MaxCost(const SgmParams& params) { return kCensusBits + params.ad_cap / 4; }
  // The selected disparity from the sums at k* - 1, k*, k* + 1 (lo, mid, hi; 0 < k* < D - 1 for
  // the parabola, else k* itself): min_disparity + sixteenths / 16, 0 where not positive.
  static float Disparity(int best, int lo, int mid, int hi, int d, float min_disparity) {
    int d16 = best * 16;
    if (best > 0 && best < d - 1) {
      const int den = std::max(lo + hi - 2 * mid, 1);
      d16 += ((lo - hi) * 16 + den) / (2 * den);  // C++ division truncates, as the shader's div_trunc
    }
    const float v = float(d16) * 0.0625f + min_disparity;
    return v > 0.f ? v : 0.f;
  }
  // The large-jump penalty between pixels of intensities a and b along a path: P2 where they
  // are alike, less across an intensity edge (where depth edges are): max(P1, P2 * 8 / (8 + |a - b|)).
  static uint32_t P2At(const SgmParams& params, int a, int b) {
    const uint32_t d = uint32_t(a > b ? a - b : b - a);
    return params.adaptive_p2 ? std::max(params.p1, params.p2 * 8 / (8 + d)) : params.p2;
  }
  static std::vector<SgmStrip> Plan(const SgmProblem& pr, const SgmParams& params);
  static void Census(const uint8_t* img, uint32_t w, uint32_t h, uint32_t* codes);
  const SgmParams& params() const { return params_; }

 private:
  std::shared_ptr<Context> ctx_;
  SgmParams params_;
  std::shared_ptr<Kernel> census_, path_, select_, right_;
  uint32_t wg_ = 64, dpi_ = 8, select_wg_ = 64, select_per_ = 4;
};

}  // namespace pomona
