// The body of gemm.comp (texel reads of the vec4 views) and gemm_storage.comp (STORAGE_READS:
// storage-buffer reads, for devices whose texel buffers are too small for a storage binding).
#include "common.glsl"

layout(constant_id = 1) const uint RM = 8;       // rows per invocation
layout(constant_id = 2) const uint RN = 4;       // columns per invocation
layout(constant_id = 3) const uint ACT = 0;      // 0 none, 1 relu, 2 gelu (tanh)
layout(constant_id = 4) const bool HAS_BIAS = true;
layout(constant_id = 5) const bool VEC4 = true;  // K % 4 == 0 (direct schedule only)
layout(constant_id = 6) const bool TILED = false;
layout(constant_id = 7) const uint BM = 64;      // tiled: tile rows (= RM * rows of invocations)
layout(constant_id = 8) const uint BN = 64;      // tiled: tile columns (= RN * columns of invocations)
layout(constant_id = 9) const uint BK = 16;      // tiled: slab depth

layout(std430, binding = 0) readonly buffer X { float x[]; };
#ifdef STORAGE_READS
layout(std430, binding = 1) readonly buffer X4 { vec4 x4[]; };
#define READ4(buf, i) buf[i]
#else
layout(binding = 1) uniform samplerBuffer x4;  // RGBA32F (direct schedule)
#define READ4(buf, i) texelFetch(buf, int(i))
#endif
layout(std430, binding = 2) readonly buffer W { float w[]; };
#ifdef STORAGE_READS
layout(std430, binding = 3) readonly buffer W4 { vec4 w4[]; };
#else
layout(binding = 3) uniform samplerBuffer w4;  // RGBA32F (direct schedule)
#endif
layout(std430, binding = 4) readonly buffer Bias { float bias[]; };
layout(std430, binding = 5) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint M; uint N; uint K; } p;

shared float As[TILED ? BK * BM : 1];
shared float Bs[TILED ? BK * BN : 1];

float activate(float v) {
  if (ACT == 1) return max(v, 0.0);
  if (ACT == 2) return gelu(v);
  return v;
}

void store(uint m, uint n, float acc) {
  if (m < p.M && n < p.N) y[m * p.N + n] = activate(acc + (HAS_BIAS ? bias[n] : 0.0));
}

void direct() {
  const uint WG = gl_WorkGroupSize.x;
  const uint m0 = gl_WorkGroupID.x * RM;
  const uint n0 = gl_WorkGroupID.y * WG * RN + gl_LocalInvocationID.x;
  float acc[RM][RN];
  [[unroll]] for (uint i = 0; i < RM; ++i)
    [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] = 0.0;
  // Rows/columns past the edge read row 0 / column 0 (always valid) and are never stored.
  uint row[RM], col[RN];
  [[unroll]] for (uint i = 0; i < RM; ++i) row[i] = (m0 + i < p.M) ? m0 + i : 0;
  [[unroll]] for (uint j = 0; j < RN; ++j) col[j] = (n0 + j * WG < p.N) ? n0 + j * WG : 0;
  if (VEC4) {
    const uint K4 = p.K / 4;
    for (uint k = 0; k < K4; ++k) {
      vec4 b[RN];
      [[unroll]] for (uint j = 0; j < RN; ++j) b[j] = READ4(w4, col[j] * K4 + k);
      [[unroll]] for (uint i = 0; i < RM; ++i) {
        vec4 a = READ4(x4, row[i] * K4 + k);
        [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] += dot(a, b[j]);
      }
    }
  } else {
    for (uint k = 0; k < p.K; ++k) {
      float b[RN];
      [[unroll]] for (uint j = 0; j < RN; ++j) b[j] = w[col[j] * p.K + k];
      [[unroll]] for (uint i = 0; i < RM; ++i) {
        float a = x[row[i] * p.K + k];
        [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] += a * b[j];
      }
    }
  }
  [[unroll]] for (uint i = 0; i < RM; ++i)
    [[unroll]] for (uint j = 0; j < RN; ++j) store(m0 + i, n0 + j * WG, acc[i][j]);
}

void tiled() {
  const uint WG = gl_WorkGroupSize.x;
  const uint TNT = BN / RN;  // invocations along N
  const uint tid = gl_LocalInvocationID.x;
  const uint tm = tid / TNT, tn = tid % TNT;
  const uint m0 = gl_WorkGroupID.x * BM, n0 = gl_WorkGroupID.y * BN;
  float acc[RM][RN];
  [[unroll]] for (uint i = 0; i < RM; ++i)
    [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] = 0.0;
  const uint slabs = (p.K + BK - 1) / BK;
  for (uint s = 0; s < slabs; ++s) {
    const uint k0 = s * BK;
    for (uint e = tid; e < BM * BK; e += WG) {  // bounded: BM*BK/WG iterations
      const uint r = e / BK, c = e % BK;
      As[c * BM + r] = (m0 + r < p.M && k0 + c < p.K) ? x[(m0 + r) * p.K + k0 + c] : 0.0;
    }
    for (uint e = tid; e < BN * BK; e += WG) {
      const uint r = e / BK, c = e % BK;
      Bs[c * BN + r] = (n0 + r < p.N && k0 + c < p.K) ? w[(n0 + r) * p.K + k0 + c] : 0.0;
    }
    barrier();
    [[unroll]] for (uint kk = 0; kk < BK; ++kk) {
      float a[RM], b[RN];
      [[unroll]] for (uint i = 0; i < RM; ++i) a[i] = As[kk * BM + tm * RM + i];
      [[unroll]] for (uint j = 0; j < RN; ++j) b[j] = Bs[kk * BN + tn + j * TNT];
      [[unroll]] for (uint i = 0; i < RM; ++i)
        [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] += a[i] * b[j];
    }
    barrier();
  }
  [[unroll]] for (uint i = 0; i < RM; ++i)
    [[unroll]] for (uint j = 0; j < RN; ++j) store(m0 + tm * RM + i, n0 + tn + j * TNT, acc[i][j]);
}

void main() {
  if (TILED) tiled(); else direct();
}
