#version 450
#extension GL_GOOGLE_include_directive : require
// Voxel grid, pass 3: one workgroup per segment writes one centroid per voxel (voxel_emit.glsl),
// in the order of each voxel's leader (its lowest slot), to the segment's first slots of
// `outp`, and the voxel count to counts[segment].
#include "common.glsl"
#include "cloud.glsl"
#include "voxel.glsl"

layout(constant_id = 1) const uint PER = 8;  // elements per invocation per round

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 2) readonly buffer BMin { uint bmin[]; };
layout(std430, binding = 3) readonly buffer BMax { uint bmax[]; };
layout(std430, binding = 4) readonly buffer TKey { uint tkey[]; };
layout(std430, binding = 5) readonly buffer TAcc { uint tacc[]; };
layout(std430, binding = 6) readonly buffer SlotOf { uint slot_of[]; };
layout(std430, binding = 7) writeonly buffer Out { vec4 outp[]; };
layout(std430, binding = 8) writeonly buffer Counts { uint counts[]; };
layout(push_constant) uniform P { uint nseg; float inv; float leaf; } p;

#include "voxel_emit.glsl"

#include "workgroup_scan.glsl"

void main() {
  uint s = gl_WorkGroupID.x;
  if (s >= p.nseg) return;
  uint start = segs[s].a.x, cap = segs[s].a.y;
  bool copy = segment_copies(s, p.inv);
  uint lid = gl_LocalInvocationID.x;
  uint total = 0u;
  uint round_size = gl_WorkGroupSize.x * PER;
  uint rounds = (cap + round_size - 1u) / round_size;
  for (uint r = 0u; r < rounds; ++r) {
    uint first = r * round_size + lid * PER;
    uint mine = 0u;
    [[unroll]] for (uint k = 0; k < PER; ++k) {
      uint e = first + k;
      if (e < cap && emits(start + e, copy)) ++mine;
    }
    uint round_total;
    uint pos = total + workgroup_scan(mine, round_total);
    [[unroll]] for (uint k = 0; k < PER; ++k) {
      uint e = first + k;
      if (e < cap && emits(start + e, copy)) outp[start + pos++] = emitted(start + e, copy, p.inv, p.leaf);
    }
    total += round_total;
  }
  if (lid == 0u) counts[s] = total;
}
