#version 450
#extension GL_GOOGLE_include_directive : require
// census_sgm, pass 1: the 9x7 centre-symmetric census of every pixel (kernels/stereo/census_sgm.h):
// bit i = I(p + o_i) > I(p - o_i) over the 31 offsets after (0, 0) in (dy, dx) order, the
// coordinates clamped to the image. The image is bytes, four a word.
#include "common.glsl"

layout(constant_id = 1) const uint PER = 4;

layout(std430, binding = 0) readonly buffer Img { uint img[]; };
layout(std430, binding = 1) writeonly buffer Codes { uint codes[]; };
layout(push_constant) uniform P { uint w, h; } p;

uint pixel(int x, int y) {
  uint i = uint(clamp(y, 0, int(p.h) - 1)) * p.w + uint(clamp(x, 0, int(p.w) - 1));
  return (img[i >> 2u] >> ((i & 3u) * 8u)) & 255u;
}

void main() {
  const uint n = p.w * p.h;
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    uint i = strided_index(k, PER);
    if (i >= n) continue;
    int y = int(i / p.w), x = int(i - uint(y) * p.w);
    uint c = 0u, bit = 0u;
    for (int dy = 0; dy <= 3; ++dy)
      for (int dx = -4; dx <= 4; ++dx) {
        if (dy == 0 && dx <= 0) continue;
        c |= (pixel(x + dx, y + dy) > pixel(x - dx, y - dy) ? 1u : 0u) << bit;
        ++bit;
      }
    codes[i] = c;
  }
}
