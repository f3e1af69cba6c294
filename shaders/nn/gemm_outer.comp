#version 450
#extension GL_GOOGLE_include_directive : require
// Gemm's outer schedule (CPU drivers, K and N multiples of 4): Y[M,N] = act(X[M,K] W^T + b)
// with the weights packed as W^T [K, N] (Gemm::PackWeights), through the sparse convolutions'
// tile (sparse_conv_tile.glsl with one kernel offset and the rows themselves as the gathered
// rows): each invocation RPT rows x GPT groups of 4 output columns, every x texel feeding GPT
// vec4 FMA chains and every weight texel RPT of them. On lavapipe 40-46 GFLOP/s against the
// direct schedule's 25-28 (BM_gemm/vulkan_*; llvmpipe neither contracts nor chains its dots).
// CIN = K, COUT = N, KV = 1 (constants 2-4); RELU (5) unused: ACT below.
#include "sparse_conv_tile.glsl"

layout(constant_id = 8) const uint ACT = 0;  // 0 none, 1 relu, 2 gelu (tanh)
layout(constant_id = 9) const uint HAS_BIAS = 1;

layout(std430, binding = 4) readonly buffer Bias { vec4 bias[]; };  // [N / 4]
layout(std430, binding = 5) writeonly buffer Y { vec4 y[]; };       // [M, N / 4]
layout(push_constant) uniform P { uint M; uint N; uint K; } p;

vec4 activate(vec4 v) {
  if (ACT == 1u) return max(v, vec4(0.0));
  if (ACT == 2u) return vec4(gelu(v.x), gelu(v.y), gelu(v.z), gelu(v.w));
  return v;
}

void main() {
  const uint tid = sp_tid(), g0 = (tid % CGT) * GPT, i0 = (tid / CGT) * RPT;
  if (i0 >= p.M) return;
  [[unroll]] for (uint r = 0; r < RPT; ++r) {
    j[r] = min(i0 + r, p.M - 1u);  // past the last row: row M-1 again, computed, not stored
    keep[r] = 1.0;
  }
  [[unroll]] for (uint e = 0; e < RPT * GPT; ++e) acc[e] = vec4(0.0);
  add_products(0u, g0);
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    if (i0 + r < p.M)
      [[unroll]] for (uint g = 0; g < GPT; ++g)
        y[(i0 + r) * CG + g0 + g] = activate(acc[r * GPT + g] + (HAS_BIAS != 0u ? bias[g0 + g] : vec4(0.0)));
}
