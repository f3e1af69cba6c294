#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_NV_cooperative_matrix : require
#extension GL_KHR_memory_scope_semantics : require
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#extension GL_KHR_shader_subgroup_basic : require
// GEMM on cooperative matrices (tensor cores; VK_NV_cooperative_matrix, Capabilities::coop_matrix):
// Y[M,N] = act(X[M,K] W[N,K]^T + bias[N]) with fp16 products and fp32 sums. A workgroup computes
// a 64 x 64 tile of Y as 4 quadrants of 2 x 2 16x16 matrices, one quadrant per subgroup; where
// the workgroup has fewer than 4 subgroups (its count is read, never assumed), they take the
// quadrants in rounds. Each 16-deep slab of X and W is converted to fp16 in shared memory (zero
// past the edges); the sums go through shared memory to the bounded, biased, activated stores.
#include "common.glsl"

layout(constant_id = 1) const uint ACT = 0;  // 0 none, 1 relu, 2 gelu (tanh)
layout(constant_id = 2) const bool HAS_BIAS = true;

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer W { float w[]; };
layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint M; uint N; uint K; } p;

const uint BM = 64, BN = 64, BK = 16;
shared float16_t As[BM * BK];  // [m][k]
shared float16_t Bs[BN * BK];  // [n][k]: W's rows, read as the column-major K x N operand
shared float Cs[BM * BN];      // the tile's sums

float activate(float v) {
  if (ACT == 1) return max(v, 0.0);
  if (ACT == 2) return gelu(v);
  return v;
}

void main() {
  const uint WG = gl_WorkGroupSize.x, tid = gl_LocalInvocationID.x;
  const uint m0 = gl_WorkGroupID.x * BM, n0 = gl_WorkGroupID.y * BN;
  const uint sg = gl_SubgroupID, nsg = gl_NumSubgroups;
  const uint rounds = (4u + nsg - 1u) / nsg;
  const uint slabs = (p.K + BK - 1u) / BK;
  for (uint round = 0u; round < rounds; ++round) {  // at most 4 rounds
    const uint q = round * nsg + sg;  // this subgroup's quadrant (none where q >= 4)
    const uint qm = (q / 2u) * 32u, qn = (q % 2u) * 32u;
    fcoopmatNV<32, gl_ScopeSubgroup, 16, 16> acc[2][2];
    [[unroll]] for (uint i = 0; i < 2; ++i)
      [[unroll]] for (uint j = 0; j < 2; ++j) acc[i][j] = fcoopmatNV<32, gl_ScopeSubgroup, 16, 16>(0.0);
    for (uint s = 0u; s < slabs; ++s) {
      const uint k0 = s * BK;
      for (uint e = tid; e < BM * BK; e += WG) {  // bounded: BM * BK / WG iterations
        const uint r = e / BK, c = e % BK;
        As[e] = float16_t((m0 + r < p.M && k0 + c < p.K) ? x[(m0 + r) * p.K + k0 + c] : 0.0);
        Bs[e] = float16_t((n0 + r < p.N && k0 + c < p.K) ? w[(n0 + r) * p.K + k0 + c] : 0.0);
      }
      barrier();
      if (q < 4u) {
        fcoopmatNV<16, gl_ScopeSubgroup, 16, 16> a[2], b[2];
        [[unroll]] for (uint i = 0; i < 2; ++i) coopMatLoadNV(a[i], As, (qm + 16u * i) * BK, BK, false);
        [[unroll]] for (uint j = 0; j < 2; ++j) coopMatLoadNV(b[j], Bs, (qn + 16u * j) * BK, BK, true);
        [[unroll]] for (uint i = 0; i < 2; ++i)
          [[unroll]] for (uint j = 0; j < 2; ++j) acc[i][j] = coopMatMulAddNV(a[i], b[j], acc[i][j]);
      }
      barrier();
    }
    if (q < 4u)
      [[unroll]] for (uint i = 0; i < 2; ++i)
        [[unroll]] for (uint j = 0; j < 2; ++j)
          coopMatStoreNV(acc[i][j], Cs, (qm + 16u * i) * BN + qn + 16u * j, BN, false);
  }
  barrier();
  for (uint e = tid; e < BM * BN; e += WG) {  // bounded: BM * BN / WG iterations
    const uint m = m0 + e / BN, n = n0 + e % BN;
    if (m < p.M && n < p.N) y[m * p.N + n] = activate(Cs[e] + (HAS_BIAS ? bias[n] : 0.0));
  }
}
