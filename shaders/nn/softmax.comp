#version 450
#extension GL_GOOGLE_include_directive : require
// Row softmax over the last dimension (max-subtracted, so large logits do not overflow). Two
// schedules by device type (kernels/nn/softmax.cpp): a row per invocation (CPU drivers), or a
// workgroup per row (GPUs: elements strided over the invocations, max and sum by a
// shared-memory tree).
#include "common.glsl"
#include "row_reduce.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint D = 16;  // row length
layout(constant_id = 2) const bool LOG = false;  // log-softmax instead
layout(constant_id = 3) const bool ROW_WG = false;  // a workgroup per row

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint rows; } p;

void per_invocation() {
  const uint r = gl_GlobalInvocationID.x;
  if (r >= p.rows) return;
  const uint base = r * D;
  float m = x[base];
  for (uint i = 1; i < D; ++i) m = max(m, x[base + i]);
  float s = 0.0;
  for (uint i = 0; i < D; ++i) s += exp(x[base + i] - m);
  if (LOG) {
    const float ls = log(s) + m;
    for (uint i = 0; i < D; ++i) y[base + i] = x[base + i] - ls;
  } else {
    const float inv = 1.0 / s;
    for (uint i = 0; i < D; ++i) y[base + i] = exp(x[base + i] - m) * inv;
  }
}

void per_workgroup() {
  const uint r = sp_group(), t = gl_LocalInvocationID.x, WG = gl_WorkGroupSize.x;
  if (r >= p.rows) return;  // the whole workgroup
  const uint base = r * D;
  float m = x[base];
  for (uint i = t; i < D; i += WG) m = max(m, x[base + i]);  // bounded: D / WG iterations
  m = wg_reduce(m, true);
  float s = 0.0;
  for (uint i = t; i < D; i += WG) s += exp(x[base + i] - m);
  s = wg_reduce(s, false);
  if (LOG) {
    const float ls = log(s) + m;
    for (uint i = t; i < D; i += WG) y[base + i] = x[base + i] - ls;
  } else {
    const float inv = 1.0 / s;
    for (uint i = t; i < D; i += WG) y[base + i] = exp(x[base + i] - m) * inv;
  }
}

void main() {
  if (ROW_WG) per_workgroup(); else per_invocation();
}
