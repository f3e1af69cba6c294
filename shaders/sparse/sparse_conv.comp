#version 450
#extension GL_GOOGLE_include_directive : require
// Sparse convolution as gather-GEMM: out[o] = act(b + sum_k W_k^T x[nbr[o, k]]) for
// o < counts[out_slot]; W is [KV, CIN, COUT] (COUT a multiple of 4), missing neighbours
// (EMPTY) contribute nothing. Each invocation computes RPT consecutive rows x GPT groups of 4
// channels: every gathered x value feeds GPT vec4 FMAs and every weight vec4 RPT of them
// (gathers are the cost on CPU drivers, which scalarise per-lane loads).
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint RPT = 4;
layout(constant_id = 2) const uint CIN = 16;
layout(constant_id = 3) const uint COUT = 16;
layout(constant_id = 4) const uint KV = 27;
layout(constant_id = 5) const uint RELU = 1;
layout(constant_id = 6) const uint GPT = 1;  // divides COUT / 4
const uint CG = COUT / 4u, CGT = CG / GPT;

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 2) readonly buffer W { vec4 w[]; };
layout(std430, binding = 3) readonly buffer B { vec4 bias[]; };
layout(std430, binding = 4) writeonly buffer Out { vec4 o[]; };
layout(std430, binding = 5) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform P { uint out_slot; } p;

void main() {
  const uint n = counts[p.out_slot];
  const uint tid = sp_tid(), g0 = (tid % CGT) * GPT, r0 = (tid / CGT) * RPT;
  if (r0 >= n) return;
  vec4 acc[RPT * GPT];
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    [[unroll]] for (uint g = 0; g < GPT; ++g) acc[r * GPT + g] = bias[g0 + g];
  for (uint k = 0; k < KV; ++k) {
    uint nb[RPT];
    bool any = false;
    [[unroll]] for (uint r = 0; r < RPT; ++r) {
      nb[r] = r0 + r < n ? nbr[(r0 + r) * KV + k] : EMPTY;
      any = any || nb[r] != EMPTY;
    }
    if (!any) continue;
    for (uint ci = 0; ci < CIN; ++ci) {
      vec4 wv[GPT];
      [[unroll]] for (uint g = 0; g < GPT; ++g) wv[g] = w[(k * CIN + ci) * CG + g0 + g];
      [[unroll]] for (uint r = 0; r < RPT; ++r)
        if (nb[r] != EMPTY) {
          const float xv = x[nb[r] * CIN + ci];
          [[unroll]] for (uint g = 0; g < GPT; ++g) acc[r * GPT + g] += xv * wv[g];
        }
    }
  }
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    if (r0 + r < n)
      [[unroll]] for (uint g = 0; g < GPT; ++g)
        o[(r0 + r) * CG + g0 + g] = RELU != 0u ? max(acc[r * GPT + g], vec4(0.0)) : acc[r * GPT + g];
}
