// The body of gemm.comp (texel reads of the vec4 views) and gemm_storage.comp (STORAGE_READS:
// storage-buffer reads, for devices whose texel buffers are too small for a storage binding).
#include "common.glsl"

layout(constant_id = 1) const uint RM = 8;       // rows per invocation
layout(constant_id = 2) const uint RN = 4;       // columns per invocation
layout(constant_id = 3) const uint ACT = 0;      // 0 none, 1 relu, 2 gelu (tanh)
layout(constant_id = 4) const bool HAS_BIAS = true;
layout(constant_id = 5) const bool VEC4 = true;  // K % 4 == 0: X and W read 4 k at a time
layout(constant_id = 6) const bool TILED = false;
layout(constant_id = 7) const uint BM = 64;      // tiled: tile rows (= RM * rows of invocations)
layout(constant_id = 8) const uint BN = 64;      // tiled: tile columns (= RN * columns of invocations)
layout(constant_id = 9) const uint BK = 16;      // tiled: slab depth

layout(std430, binding = 0) readonly buffer X { float x[]; };
#ifdef STORAGE_READS
layout(std430, binding = 1) readonly buffer X4 { vec4 x4[]; };
#define READ4(buf, i) buf[i]
#else
layout(binding = 1) uniform samplerBuffer x4;  // RGBA32F (read where K % 4 == 0)
#define READ4(buf, i) texelFetch(buf, int(i))
#endif
layout(std430, binding = 2) readonly buffer W { float w[]; };
#ifdef STORAGE_READS
layout(std430, binding = 3) readonly buffer W4 { vec4 w4[]; };
#else
layout(binding = 3) uniform samplerBuffer w4;  // RGBA32F (read where K % 4 == 0)
#endif
layout(std430, binding = 4) readonly buffer Bias { float bias[]; };
layout(std430, binding = 5) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint M; uint N; uint K; } p;

// Tiled: the slabs stored k-major, each row padded by one float so that the transposing stores
// of a warp's consecutive k fall in different banks (a stride of BM or BN floats, a multiple of
// the bank count, would put them all in one).
const uint PAD = 1;
shared float As[TILED ? BK * (BM + PAD) : 1];
shared float Bs[TILED ? BK * (BN + PAD) : 1];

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

// One BK-deep slab of rows [r0, r0 + R) of a [*, K] matrix into S[k][r] (row stride R + PAD),
// zero past rows `rows` and past K. VEC4: each invocation reads 16 aligned bytes (4 consecutive k
// of one row, BK / 4 invocations to a row's slab): the loads of a warp cover whole segments.
#define LOAD_SLAB(S, SRC, SRC4, r0, rows, R)                                                  \
  if (VEC4) {                                                                                 \
    const uint K4 = p.K / 4, Q = BK / 4;                                                      \
    for (uint e = tid; e < R * Q; e += WG) { /* bounded: R * BK / (4 * WG) iterations */      \
      const uint r = e / Q, c4 = e % Q, k = k0 + 4 * c4;                                      \
      const vec4 v = (r0 + r < rows && k < p.K) ? READ4(SRC4, (r0 + r) * K4 + k / 4) : vec4(0.0); \
      S[(4 * c4) * (R + PAD) + r] = v.x;                                                      \
      S[(4 * c4 + 1) * (R + PAD) + r] = v.y;                                                  \
      S[(4 * c4 + 2) * (R + PAD) + r] = v.z;                                                  \
      S[(4 * c4 + 3) * (R + PAD) + r] = v.w;                                                  \
    }                                                                                         \
  } else {                                                                                    \
    for (uint e = tid; e < R * BK; e += WG) { /* bounded: R * BK / WG iterations */           \
      const uint r = e / BK, c = e % BK;                                                      \
      S[c * (R + PAD) + r] = (r0 + r < rows && k0 + c < p.K) ? SRC[(r0 + r) * p.K + k0 + c] : 0.0; \
    }                                                                                         \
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
    LOAD_SLAB(As, x, x4, m0, p.M, BM)
    LOAD_SLAB(Bs, w, w4, n0, p.N, BN)
    barrier();
    [[unroll]] for (uint kk = 0; kk < BK; ++kk) {
      float a[RM], b[RN];
      // a: the same few addresses across a warp (broadcast); b: consecutive tn, consecutive banks.
      [[unroll]] for (uint i = 0; i < RM; ++i) a[i] = As[kk * (BM + PAD) + tm * RM + i];
      [[unroll]] for (uint j = 0; j < RN; ++j) b[j] = Bs[kk * (BN + PAD) + tn + j * TNT];
      [[unroll]] for (uint i = 0; i < RM; ++i)
        [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] = fma(a[i], b[j], acc[i][j]);
    }
    barrier();
  }
  [[unroll]] for (uint i = 0; i < RM; ++i)
    [[unroll]] for (uint j = 0; j < RN; ++j) store(m0 + tm * RM + i, n0 + tn + j * TNT, acc[i][j]);
}

void main() {
  if (TILED) tiled(); else direct();
}
