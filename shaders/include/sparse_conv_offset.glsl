// The body of sparse_conv_offset.comp (texel reads) and sparse_conv_offset_storage.comp
// (STORAGE_READS): one kernel offset k of a sparse convolution over that offset's pair list
// (SparseConv's offset schedule): out[o] += W_k^T x[nbr[o, k]] for the outputs o in list k.
// Only present neighbours are computed (a fruitlet's voxel shell has 15-37 % of them; the fused
// shader computes every row of a tile for an offset any of them has). An output appears once in
// a list, so no two invocations write one row. The offsets take turns over p.slabs accumulators
// (out and up to two partial sums, bound at 5 in turn), so that consecutive dispatches touch
// different buffers and share one barrier; each accumulator's offsets add in order, so the sums
// do not depend on the order a list was built in. The last dispatch (p.final != 0) takes every
// output row instead of a list (its offset is the centre, which a submanifold map has for every
// row; a missing neighbour reads row 0 weighted 0) and writes act(out + partials + b + W_k^T x).
// Each invocation: RPT entries x GPT groups of 4 output channels.
#include "sparse_conv_tile.glsl"

layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 3) readonly buffer Lists { uint list[]; };        // [KV, max_out]
layout(std430, binding = 4) readonly buffer ListCounts { uint list_count[]; };  // [KV]
// The partial sums (bindings 8 and 9) the last dispatch adds when p.slabs is 2 and 3.
#ifdef STORAGE_READS
layout(std430, binding = 5) buffer Out { vec4 o[]; };
layout(std430, binding = 8) readonly buffer Partial1 { vec4 q1[]; };
layout(std430, binding = 9) readonly buffer Partial2 { vec4 q2[]; };
vec4 load_out(uint e) { return o[e]; }
void store_out(uint e, vec4 v) { o[e] = v; }
vec4 load_partial1(uint e) { return q1[e]; }
vec4 load_partial2(uint e) { return q2[e]; }
#else
// A storage texel buffer: llvmpipe reads and writes a texel per lane, a storage buffer a float
// per lane (in a loop with a branch each).
layout(binding = 5, rgba32f) uniform restrict imageBuffer o;
layout(binding = 8, rgba32f) uniform restrict readonly imageBuffer q1;
layout(binding = 9, rgba32f) uniform restrict readonly imageBuffer q2;
vec4 load_out(uint e) { return imageLoad(o, int(e)); }
void store_out(uint e, vec4 v) { imageStore(o, int(e), v); }
vec4 load_partial1(uint e) { return imageLoad(q1, int(e)); }
vec4 load_partial2(uint e) { return imageLoad(q2, int(e)); }
#endif
layout(std430, binding = 6) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 7) readonly buffer B { vec4 bias[]; };
layout(push_constant) uniform P { uint k, max_out, out_slot, final, slabs; } p;

void main() {
  const bool last = p.final != 0u;
  const uint n = min(last ? counts[p.out_slot] : list_count[p.k], p.max_out);
  const uint tid = sp_tid(), g0 = (tid % CGT) * GPT, i0 = (tid / CGT) * RPT;
  if (i0 >= n) return;
  uint orow[RPT];
  [[unroll]] for (uint r = 0; r < RPT; ++r) {
    // Past the end: entry i0's rows again (computed, not written).
    const uint i = i0 + r < n ? i0 + r : i0;
    orow[r] = last ? i : list[p.k * p.max_out + i];
    j[r] = nbr[orow[r] * KV + p.k];
    keep[r] = j[r] != EMPTY ? 1.0 : 0.0;
    j[r] = j[r] != EMPTY ? j[r] : 0u;
  }
  [[unroll]] for (uint e = 0; e < RPT * GPT; ++e) acc[e] = vec4(0.0);
  add_products(p.k, g0);
  [[unroll]] for (uint r = 0; r < RPT; ++r)
    if (i0 + r < n)
      [[unroll]] for (uint g = 0; g < GPT; ++g) {
        const uint e = orow[r] * CG + g0 + g;
        vec4 v = load_out(e) + acc[r * GPT + g];
        if (last && p.slabs > 1u) v += load_partial1(e);
        if (last && p.slabs > 2u) v += load_partial2(e);
        store_out(e, !last ? v : RELU != 0u ? max(v + bias[g0 + g], vec4(0.0)) : v + bias[g0 + g]);
      }
}
