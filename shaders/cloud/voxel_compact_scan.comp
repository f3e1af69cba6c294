#version 450
#extension GL_GOOGLE_include_directive : require
// Voxel grid, GPU schedule: per segment, its chunks' first output slots (an exclusive scan of
// voxel_compact_count's counts, in chunk order) and its voxel count.
#include "common.glsl"
#include "cloud.glsl"

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer ChunkCount { uint chunk_count[]; };
layout(std430, binding = 2) writeonly buffer ChunkBase { uint chunk_base[]; };
layout(std430, binding = 3) writeonly buffer Counts { uint counts[]; };
layout(push_constant) uniform P { uint nseg; } p;

void main() {
  const uint s = gl_GlobalInvocationID.x;
  if (s >= p.nseg) return;
  const uint c0 = segs[s].b.z, n = segs[s].b.w;
  uint base = 0u;
  for (uint j = 0u; j < n; ++j) {
    chunk_base[c0 + j] = base;
    base += chunk_count[c0 + j];
  }
  counts[s] = base;
}
