// The body of sparse_conv.comp (texel reads) and sparse_conv_storage.comp (STORAGE_READS:
// storage-buffer reads, for devices whose texel buffers are too small for a storage binding).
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

#ifdef STORAGE_READS
layout(std430, binding = 0) readonly buffer X { float x[]; };
#else
layout(binding = 0) uniform samplerBuffer x;  // RGBA32F texels where X4, else R32F
#endif
layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
#ifdef STORAGE_READS
layout(std430, binding = 2) readonly buffer W { vec4 w[]; };
#else
layout(binding = 2) uniform samplerBuffer w;  // RGBA32F
#endif
layout(std430, binding = 3) readonly buffer B { vec4 bias[]; };
layout(std430, binding = 4) writeonly buffer Out { vec4 o[]; };
layout(std430, binding = 5) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform P { uint out_slot; } p;

// Texel i of x (4 channels where X4, else 1) and of W.
#ifdef STORAGE_READS
vec4 read_x(uint i) { return X4 != 0u ? vec4(x[4u * i], x[4u * i + 1u], x[4u * i + 2u], x[4u * i + 3u]) : vec4(x[i]); }
vec4 read_w(uint i) { return w[i]; }
#else
vec4 read_x(uint i) { return texelFetch(x, int(i)); }
vec4 read_w(uint i) { return texelFetch(w, int(i)); }
#endif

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
        xq[r] = read_x(X4 != 0u ? j * (CIN / 4u) + c0 / 4u : j * CIN + c0);
        xq[r] *= nb[r] != EMPTY ? 1.0 : 0.0;
      }
      [[unroll]] for (uint c = 0; c < XS; ++c) {
        vec4 wv[GPT];
        [[unroll]] for (uint g = 0; g < GPT; ++g) wv[g] = read_w((k * CIN + c0 + c) * CG + g0 + g);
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
