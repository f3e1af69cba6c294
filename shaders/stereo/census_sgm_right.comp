#version 450
#extension GL_GOOGLE_include_directive : require
// census_sgm, pass 4: the right view of a strip from the same path sums: at right pixel x_r,
// min_disparity + the k of least S(x_r + k, k) over x_r + k < w, the lowest k on ties
// (kernels/stereo/census_sgm.h).
#include "common.glsl"

layout(constant_id = 1) const uint PER = 4;

layout(std430, binding = 0) readonly buffer Sums { uint sums[]; };
layout(std430, binding = 1) writeonly buffer Out { float outr[]; };
layout(push_constant) uniform P { uint w, d, first, rows; float min_disparity; } p;

uint sum_at(uint pixel, uint k) {
  return (sums[pixel * ((p.d + 1u) / 2u) + k / 2u] >> ((k & 1u) * 16u)) & 0xffffu;
}

void main() {
  const uint n = p.rows * p.w;
  [[unroll]] for (uint e = 0; e < PER; ++e) {
    uint i = strided_index(e, PER);
    if (i >= n) continue;
    const uint r = i / p.w, xr = i - r * p.w;
    uint best = 0u, s_best = sum_at(i, 0u);
    for (uint k = 1u; k < p.d && xr + k < p.w; ++k) {
      const uint s = sum_at(i + k, k);
      if (s < s_best) best = k, s_best = s;
    }
    outr[(p.first + r) * p.w + xr] = float(best) + p.min_disparity;
  }
}
