#version 450
#extension GL_GOOGLE_include_directive : require
// The per-offset pair lists of a kernel map for SparseConv's offset schedule: every present
// neighbour (o, k) of the first counts[out_slot] outputs appends o to list k (an atomic slot;
// the order within a list does not change any sum, see sparse_conv_offset.glsl). list_count
// must be zero before. Offset p.skip (the final pass's, which takes every row) gets no list:
// its count is the row count, for RowGrid to size that pass.
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint KV = 27;

layout(std430, binding = 0) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 1) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 2) writeonly buffer Lists { uint list[]; };  // [KV, max_out]
layout(std430, binding = 3) buffer ListCounts { uint list_count[]; };  // [KV]
layout(push_constant) uniform P { uint out_slot, max_out, skip; } p;

void main() {
  const uint tid = sp_tid(), o = tid / KV, k = tid % KV;
  if (tid == 0u) list_count[p.skip] = min(counts[p.out_slot], p.max_out);
  if (o >= min(counts[p.out_slot], p.max_out) || k == p.skip || nbr[tid] == EMPTY) return;
  list[k * p.max_out + atomicAdd(list_count[k], 1u)] = o;
}
