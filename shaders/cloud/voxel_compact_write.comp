#version 450
#extension GL_GOOGLE_include_directive : require
// Voxel grid, GPU schedule, second half of pass 3: one workgroup per chunk writes its emitting
// slots' centroids (voxel_emit.glsl) in slot order from the segment's start + the chunk's base
// (voxel_compact_scan.comp): the same output as voxel_compact.comp, a chunk at a time.
#include "common.glsl"
#include "cloud.glsl"
#include "voxel.glsl"

layout(constant_id = 1) const uint PER = 8;  // wg * PER = kCloudChunk

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer ChunkSeg { uint chunk_seg[]; };
layout(std430, binding = 2) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 3) readonly buffer BMin { uint bmin[]; };
layout(std430, binding = 4) readonly buffer BMax { uint bmax[]; };
layout(std430, binding = 5) readonly buffer TKey { uint tkey[]; };
layout(std430, binding = 6) readonly buffer TAcc { uint tacc[]; };
layout(std430, binding = 7) readonly buffer SlotOf { uint slot_of[]; };
layout(std430, binding = 8) readonly buffer ChunkBase { uint chunk_base[]; };
layout(std430, binding = 9) writeonly buffer Out { vec4 outp[]; };
layout(push_constant) uniform P { uint nchunks; float inv; float leaf; } p;

#include "voxel_emit.glsl"

#include "workgroup_scan.glsl"

void main() {
  const uint c = gl_WorkGroupID.x, lid = gl_LocalInvocationID.x;
  if (c >= p.nchunks) return;
  const uint s = chunk_seg[c];
  const uint start = segs[s].a.x, cap = segs[s].a.y;
  const uint first = (c - segs[s].b.z) * gl_WorkGroupSize.x * PER + lid * PER;
  const bool copy = segment_copies(s, p.inv);
  uint mine = 0u;
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint e = first + k;
    if (e < cap && emits(start + e, copy)) ++mine;
  }
  uint chunk_total;
  uint pos = start + chunk_base[c] + workgroup_scan(mine, chunk_total);
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint e = first + k;
    if (e < cap && emits(start + e, copy)) outp[pos++] = emitted(start + e, copy, p.inv, p.leaf);
  }
}
