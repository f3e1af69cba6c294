#version 450
#extension GL_GOOGLE_include_directive : require
// Left-right consistency: a left disparity d at (x, y) survives when the right disparity at
// xr = round(x - d) (floor(x - d + 0.5)) is valid and |d - dR(xr, y)| <= max_diff; otherwise 0.
// Invalid means <= 0 or non-finite. Several images of the same size at once.
#include "common.glsl"

layout(constant_id = 1) const uint PER = 16;

layout(std430, binding = 0) readonly buffer L { float dl[]; };
layout(std430, binding = 1) readonly buffer R { float dr[]; };
layout(std430, binding = 2) writeonly buffer O { float o[]; };
layout(push_constant) uniform P { uint w, h, n; float max_diff; } p;

bool valid(float v) { return valid_disparity(v); }

void main() {
  const uint plane = p.w * p.h;
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    uint i = strided_index(k, PER);
    if (i >= p.n) continue;
    uint img = i / plane, r = i - img * plane;
    uint y = r / p.w, x = r - y * p.w;
    float d = dl[i];
    float out_v = 0.0;
    if (valid(d)) {
      float xr = floor(float(x) - d + 0.5);
      if (xr >= 0.0 && xr < float(p.w)) {
        float d2 = dr[img * plane + y * p.w + uint(xr)];
        if (valid(d2) && abs(d - d2) <= p.max_diff) out_v = d;
      }
    }
    o[i] = out_v;
  }
}
