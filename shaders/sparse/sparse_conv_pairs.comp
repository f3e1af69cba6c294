#version 450
#extension GL_GOOGLE_include_directive : require
// The per-offset pair lists of a kernel map for SparseConv's offset and gather schedules: every
// present neighbour (o, k) of the first counts[out_slot] outputs appends o to list k (an atomic
// slot; the order within a list does not change any sum, see sparse_conv_offset.glsl).
// list_count must be zero before. Offset p.skip (the final pass's, which takes every row) gets
// no list: its count is the row count, for RowGrid to size that pass. The same pass zeroes the
// first p.slabs accumulators' rows below the count (the KV invocations of a row share its
// slabs x CG vec4s), so that the offsets' passes find them zero without a fill of the whole
// capacity.
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint KV = 27;
layout(constant_id = 2) const uint CG = 1;  // vec4 groups of an output row (COUT / 4)

layout(std430, binding = 0) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 1) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 2) writeonly buffer Lists { uint list[]; };  // [KV, max_out]
layout(std430, binding = 3) buffer ListCounts { uint list_count[]; };  // [KV]
layout(std430, binding = 4) writeonly buffer Acc0 { vec4 acc0[]; };    // out
layout(std430, binding = 5) writeonly buffer Acc1 { vec4 acc1[]; };    // the partial sums (when
layout(std430, binding = 6) writeonly buffer Acc2 { vec4 acc2[]; };    // p.slabs is 2 and 3)
layout(push_constant) uniform P { uint out_slot, max_out, skip, slabs; } p;

void main() {
  const uint tid = sp_tid(), o = tid / KV, k = tid % KV;
  const uint n = min(counts[p.out_slot], p.max_out);
  if (tid == 0u) list_count[p.skip] = n;
  if (o >= n) return;
  for (uint e = k; e < p.slabs * CG; e += KV) {  // at most ceil(3 * CG / KV) steps
    const uint at = o * CG + e % CG, s = e / CG;
    if (s == 0u) acc0[at] = vec4(0.0);
    else if (s == 1u) acc1[at] = vec4(0.0);
    else acc2[at] = vec4(0.0);
  }
  if (k == p.skip || nbr[tid] == EMPTY) return;
  list[k * p.max_out + atomicAdd(list_count[k], 1u)] = o;
}
