#version 450
#extension GL_GOOGLE_include_directive : require
// LayerNorm over the last dimension: y = (x - mean) / sqrt(var + eps) * gamma + beta, with the
// biased variance as torch.nn.LayerNorm. Two schedules by device type (kernels/nn/layernorm.cpp):
// a row per invocation (CPU drivers: a workgroup is one thread's SIMD lanes, rows are many and
// short), or a workgroup per row (GPUs: the row's elements strided over the invocations, so
// loads coalesce; the sums by a shared-memory tree). Means multiply by the host's 1 / D.
#include "common.glsl"
#include "row_reduce.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint D = 256;  // row length
layout(constant_id = 2) const float EPS = 1e-5;
layout(constant_id = 3) const bool ROW_WG = false;  // a workgroup per row
layout(constant_id = 4) const float INV_D = 1.0 / 256.0;

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer G { float gamma[]; };
layout(std430, binding = 2) readonly buffer B { float beta[]; };
layout(std430, binding = 3) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint rows; } p;

void per_invocation() {
  const uint r = gl_GlobalInvocationID.x;
  if (r >= p.rows) return;
  const uint base = r * D;
  float mean = 0.0;
  for (uint i = 0; i < D; ++i) mean += x[base + i];
  mean *= INV_D;
  float var = 0.0;
  for (uint i = 0; i < D; ++i) {
    float d = x[base + i] - mean;
    var += d * d;
  }
  const float inv = inversesqrt(var * INV_D + EPS);
  for (uint i = 0; i < D; ++i) y[base + i] = (x[base + i] - mean) * inv * gamma[i] + beta[i];
}

void per_workgroup() {
  const uint r = sp_group(), t = gl_LocalInvocationID.x, WG = gl_WorkGroupSize.x;
  if (r >= p.rows) return;  // the whole workgroup
  const uint base = r * D;
  float s = 0.0;
  for (uint i = t; i < D; i += WG) s += x[base + i];  // bounded: D / WG iterations
  const float mean = wg_reduce(s, false) * INV_D;
  float v = 0.0;
  for (uint i = t; i < D; i += WG) {
    const float d = x[base + i] - mean;
    v += d * d;
  }
  const float inv = inversesqrt(wg_reduce(v, false) * INV_D + EPS);
  for (uint i = t; i < D; i += WG) y[base + i] = (x[base + i] - mean) * inv * gamma[i] + beta[i];
}

void main() {
  if (ROW_WG) per_workgroup(); else per_invocation();
}
