#version 450
#extension GL_GOOGLE_include_directive : require
// census_sgm, pass 4: the right view's disparity from its keys: min_disparity + k, 0 where no
// valid left pixel landed.
#include "common.glsl"

layout(constant_id = 1) const uint PER = 4;

layout(std430, binding = 0) readonly buffer Keys { uint keys[]; };
layout(std430, binding = 1) writeonly buffer Out { float outr[]; };
layout(push_constant) uniform P { uint n; float min_disparity; } p;

void main() {
  [[unroll]] for (uint e = 0; e < PER; ++e) {
    uint i = strided_index(e, PER);
    if (i >= p.n) continue;
    const uint key = keys[i];
    outr[i] = key == 0xffffffffu ? 0.0 : float(key & 0xffffu) + p.min_disparity;
  }
}
