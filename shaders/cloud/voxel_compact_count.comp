#version 450
#extension GL_GOOGLE_include_directive : require
// Voxel grid, pass 3 on a GPU's schedule, first half: one workgroup per chunk of a segment
// (kCloudChunk slots, kernels/cloud/cloud_layout.h) instead of one per segment: how many of the
// chunk's slots emit (voxel_emit.glsl), into chunk_count; then one invocation per segment turns
// its chunks' counts into their first output slots and the segment's voxel count.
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
layout(std430, binding = 8) writeonly buffer ChunkCount { uint chunk_count[]; };
layout(push_constant) uniform P { uint nchunks; float inv; } p;

#include "voxel_emit.glsl"

shared uint total;

void main() {
  const uint c = gl_WorkGroupID.x, lid = gl_LocalInvocationID.x;
  if (c >= p.nchunks) return;
  const uint s = chunk_seg[c];
  const uint start = segs[s].a.x, cap = segs[s].a.y, first = (c - segs[s].b.z) * gl_WorkGroupSize.x * PER;
  const bool copy = segment_copies(s, p.inv);
  if (lid == 0u) total = 0u;
  barrier();
  uint mine = 0u;
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint e = first + k * gl_WorkGroupSize.x + lid;
    if (e < cap && emits(start + e, copy)) ++mine;
  }
  atomicAdd(total, mine);
  barrier();
  if (lid == 0u) chunk_count[c] = total;
}
