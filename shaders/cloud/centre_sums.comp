#version 450
#extension GL_GOOGLE_include_directive : require
// Centre, GPU schedule, pass 1: one workgroup per segment (centre.comp takes one per image):
// the sum of the segment's kept points when kept[segment] >= min_points, else 0, as a
// fixed-order tree sum (deterministic). Pass 2 (centre_offsets.comp) adds an image's sums.
#include "common.glsl"
#include "cloud.glsl"

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 2) readonly buffer Keep { uint keep[]; };
layout(std430, binding = 3) readonly buffer Kept { uint kept[]; };
layout(std430, binding = 4) writeonly buffer SegSum { vec4 seg_sum[]; };
layout(push_constant) uniform P { uint nseg; uint min_points; } p;

shared vec3 red[gl_WorkGroupSize.x];

void main() {
  const uint s = gl_WorkGroupID.x, lid = gl_LocalInvocationID.x;
  if (s >= p.nseg) return;
  precise vec3 acc = vec3(0.0);
  if (kept[s] >= p.min_points) {
    const uint start = segs[s].a.x, cap = segs[s].a.y;
    for (uint e = lid; e < cap; e += gl_WorkGroupSize.x)
      if (keep[start + e] != 0u) acc += pts[start + e].xyz;
  }
  red[lid] = acc;
  barrier();
  for (uint off = gl_WorkGroupSize.x / 2u; off > 0u; off >>= 1u) {
    if (lid < off) {
      precise vec3 t = red[lid] + red[lid + off];
      red[lid] = t;
    }
    barrier();
  }
  if (lid == 0u) seg_sum[s] = vec4(red[0], 0.0);
}
