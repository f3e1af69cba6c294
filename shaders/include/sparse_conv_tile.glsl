// What sparse_conv.glsl (fused schedule) and sparse_conv_offset.glsl (offset schedule) share:
// the specialization constants, the reads of x and W (texel buffers, or storage buffers with
// STORAGE_READS), and one invocation's products for one kernel offset: RPT gathered rows x GPT
// groups of 4 output channels, every x value feeding GPT vec4 FMAs and every W vec4 RPT of them.
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint RPT = 8;
layout(constant_id = 2) const uint CIN = 16;
layout(constant_id = 3) const uint COUT = 16;
layout(constant_id = 4) const uint KV = 27;
layout(constant_id = 5) const uint RELU = 1;
layout(constant_id = 6) const uint GPT = 1;  // divides COUT / 4
layout(constant_id = 7) const uint X4 = 0;   // CIN % 4 == 0: x read 4 channels at a time
const uint CG = COUT / 4u, CGT = CG / GPT, XS = X4 != 0u ? 4u : 1u;

// Texel i of x (4 channels where X4, else 1) and of W.
#ifdef STORAGE_READS
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 2) readonly buffer W { vec4 w[]; };
vec4 read_x(uint i) { return X4 != 0u ? vec4(x[4u * i], x[4u * i + 1u], x[4u * i + 2u], x[4u * i + 3u]) : vec4(x[i]); }
vec4 read_w(uint i) { return w[i]; }
#else
layout(binding = 0) uniform samplerBuffer x;  // RGBA32F texels where X4, else R32F
layout(binding = 2) uniform samplerBuffer w;  // RGBA32F
vec4 read_x(uint i) { return texelFetch(x, int(i)); }
vec4 read_w(uint i) { return texelFetch(w, int(i)); }
#endif

// One invocation's tile (private per invocation; glslang takes no arrays sized by
// specialization constants as function parameters): its gathered rows j, keep (0: a missing
// neighbour, whose j is a valid row 0, rather than a branch per row), and its sums.
uint j[RPT];
float keep[RPT];
vec4 acc[RPT * GPT];

// acc[r * GPT + g] += keep[r] * W_k[:, g0 + g]^T x[j[r]]. Each step's XS products reach acc in
// one assignment: llvmpipe writes a loop-carried value back under the lanes' mask (load, blend,
// store) on every assignment. fma: llvmpipe contracts no a * b + c by itself.
void add_products(uint k, uint g0) {
  for (uint c0 = 0; c0 < CIN; c0 += XS) {
    vec4 xq[RPT];
    [[unroll]] for (uint r = 0; r < RPT; ++r)
      xq[r] = keep[r] * read_x(X4 != 0u ? j[r] * (CIN / 4u) + c0 / 4u : j[r] * CIN + c0);
    vec4 w0[GPT], w1[GPT], w2[GPT], w3[GPT];
    [[unroll]] for (uint g = 0; g < GPT; ++g) {
      w0[g] = read_w((k * CIN + c0) * CG + g0 + g);
      if (XS == 4u) {
        w1[g] = read_w((k * CIN + c0 + 1u) * CG + g0 + g);
        w2[g] = read_w((k * CIN + c0 + 2u) * CG + g0 + g);
        w3[g] = read_w((k * CIN + c0 + 3u) * CG + g0 + g);
      }
    }
    [[unroll]] for (uint r = 0; r < RPT; ++r)
      [[unroll]] for (uint g = 0; g < GPT; ++g)
        acc[r * GPT + g] = XS == 4u ? fma(vec4(xq[r].w), w3[g], fma(vec4(xq[r].z), w2[g],
                                          fma(vec4(xq[r].y), w1[g], fma(vec4(xq[r].x), w0[g], acc[r * GPT + g]))))
                                    : fma(vec4(xq[r].x), w0[g], acc[r * GPT + g]);
  }
}
