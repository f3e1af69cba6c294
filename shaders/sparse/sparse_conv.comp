#version 450
#extension GL_GOOGLE_include_directive : require
// Sparse convolution as gather-GEMM: out[o] = act(b + sum_k W_k^T x[nbr[o, k]]) for
// o < counts[out_slot]; W is [KV, CIN, COUT] (COUT a multiple of 4), missing neighbours
// (EMPTY) contribute nothing. Each invocation computes RPT consecutive rows x GPT groups of 4
// channels: every gathered x value feeds GPT vec4 FMAs and every weight vec4 RPT of them
// (gathers are the cost on CPU drivers). x and W are read through uniform texel buffers:
// lavapipe (Mesa 22) loads a storage buffer from a varying address with a branch and a scalar
// load per lane and component, a texel in one fetch per lane. Where CIN % 4 == 0 a texel of x
// is 4 input channels; a missing neighbour is row 0 weighted 0 rather than a branch per row.
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint RPT = 4;
layout(constant_id = 2) const uint CIN = 16;
layout(constant_id = 3) const uint COUT = 16;
layout(constant_id = 4) const uint KV = 27;
layout(constant_id = 5) const uint RELU = 1;
layout(constant_id = 6) const uint GPT = 1;  // divides COUT / 4
layout(constant_id = 7) const uint X4 = 0;  // CIN % 4 == 0: x read 4 channels at a time
const uint CG = COUT / 4u, CGT = CG / GPT, XS = X4 != 0u ? 4u : 1u;

layout(binding = 0) uniform samplerBuffer x;  // RGBA32F texels where X4, else R32F
layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(binding = 2) uniform samplerBuffer w;  // RGBA32F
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
    for (uint c0 = 0; c0 < CIN; c0 += XS) {
      // RPT rows' next XS input channels (a missing neighbour reads row 0, weighted 0).
      vec4 xq[RPT];
      [[unroll]] for (uint r = 0; r < RPT; ++r) {
        const uint j = nb[r] != EMPTY ? nb[r] : 0u;
        xq[r] = texelFetch(x, int(X4 != 0u ? j * (CIN / 4u) + c0 / 4u : j * CIN + c0));
        xq[r] *= nb[r] != EMPTY ? 1.0 : 0.0;
      }
      [[unroll]] for (uint c = 0; c < XS; ++c) {
        vec4 wv[GPT];
        [[unroll]] for (uint g = 0; g < GPT; ++g) wv[g] = texelFetch(w, int((k * CIN + c0 + c) * CG + g0 + g));
        [[unroll]] for (uint r = 0; r < RPT; ++r)
          [[unroll]] for (uint g = 0; g < GPT; ++g) acc[r * GPT + g] += xq[r][c] * wv[g];
      }
    }
  }
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    if (r0 + r < n)
      [[unroll]] for (uint g = 0; g < GPT; ++g)
        o[(r0 + r) * CG + g0 + g] = RELU != 0u ? max(acc[r * GPT + g], vec4(0.0)) : acc[r * GPT + g];
}
