#version 450
#extension GL_GOOGLE_include_directive : require
// census_sgm, pass 3: per pixel of a strip, the disparity of least path sum, the uniqueness
// test and OpenCV's integer subpixel parabola (kernels/stereo/census_sgm.h). Invalid pixels
// (x < D - 1, not unique) get 0.
#include "common.glsl"

layout(constant_id = 1) const uint PER = 4;

layout(std430, binding = 0) readonly buffer Sums { uint sums[]; };
layout(std430, binding = 1) writeonly buffer Out { float outl[]; };
layout(push_constant) uniform P { uint w, d, first, rows, uniqueness; float min_disparity; } p;

uint sum_at(uint base, uint k) { return (sums[base + k / 2u] >> ((k & 1u) * 16u)) & 0xffffu; }

// a / b rounded toward zero, as C++'s integer division
int div_trunc(int a, int b) { return a >= 0 ? a / b : -((-a) / b); }

void main() {
  const uint n = p.rows * p.w, words = (p.d + 1u) / 2u;
  [[unroll]] for (uint e = 0; e < PER; ++e) {
    uint i = strided_index(e, PER);
    if (i >= n) continue;
    const uint r = i / p.w, x = i - r * p.w;
    const uint o = (p.first + r) * p.w + x;
    float v = 0.0;
    if (x + 1u >= p.d) {
      const uint base = i * words;
      uint best = 0u, s_best = sum_at(base, 0u);
      for (uint k = 1u; k < p.d; ++k) {
        const uint s = sum_at(base, k);
        if (s < s_best) best = k, s_best = s;
      }
      bool unique = true;
      for (uint k = 0u; k < p.d; ++k)
        if ((k + 1u < best || k > best + 1u) && sum_at(base, k) * (100u - p.uniqueness) < s_best * 100u) unique = false;
      if (unique) {
        int d16 = int(best) * 16;
        if (best > 0u && best + 1u < p.d) {
          const int lo = int(sum_at(base, best - 1u)), hi = int(sum_at(base, best + 1u));
          const int den = max(lo + hi - 2 * int(s_best), 1);
          d16 += div_trunc((lo - hi) * 16 + den, 2 * den);
        }
        v = max(float(d16) * 0.0625 + p.min_disparity, 0.0);
      }
    }
    outl[o] = v;
  }
}
