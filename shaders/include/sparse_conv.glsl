// The body of sparse_conv.comp (texel reads) and sparse_conv_storage.comp (STORAGE_READS:
// storage-buffer reads, for devices whose texel buffers are too small for a storage binding).
#include "sparse_conv_tile.glsl"

layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 3) readonly buffer B { vec4 bias[]; };
layout(std430, binding = 4) writeonly buffer Out { vec4 o[]; };
layout(std430, binding = 5) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform P { uint out_slot; } p;

void main() {
  const uint n = counts[p.out_slot];
  const uint tid = sp_tid(), g0 = (tid % CGT) * GPT, r0 = (tid / CGT) * RPT;
  if (r0 >= n) return;
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    [[unroll]] for (uint g = 0; g < GPT; ++g) acc[r * GPT + g] = bias[g0 + g];
  for (uint k = 0; k < KV; ++k) {
    bool any = false;
    [[unroll]] for (uint r = 0; r < RPT; ++r) {
      const uint nb = r0 + r < n ? nbr[(r0 + r) * KV + k] : EMPTY;
      any = any || nb != EMPTY;
      keep[r] = nb != EMPTY ? 1.0 : 0.0;
      j[r] = nb != EMPTY ? nb : 0u;
    }
    if (any) add_products(k, g0);
  }
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    if (r0 + r < n)
      [[unroll]] for (uint g = 0; g < GPT; ++g)
        o[(r0 + r) * CG + g0 + g] = RELU != 0u ? max(acc[r * GPT + g], vec4(0.0)) : acc[r * GPT + g];
}
