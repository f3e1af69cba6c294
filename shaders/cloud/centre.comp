#version 450
#extension GL_GOOGLE_include_directive : require
// Minimum point count and per-image centring, one workgroup per image: segments with
// kept[segment] >= min_points have a cloud; the offset is the mean of all their kept points
// (a fixed-order tree sum, so it is deterministic); their points minus the offset are packed
// from the image's first slot, segment by segment, in slot order, with the segment's mask id.
// seg_out[segment] = (first output slot, points, has cloud, 0);
// image_out[image] = (offset, points as float).
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 8;
layout(constant_id = 2) const uint MAX_SEGS = 4096;

layout(std430, binding = 0) readonly buffer Images { CloudImage images[]; };
layout(std430, binding = 1) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 2) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 3) readonly buffer Keep { uint keep[]; };
layout(std430, binding = 4) readonly buffer Kept { uint kept[]; };
layout(std430, binding = 5) writeonly buffer OutPts { vec4 outp[]; };
layout(std430, binding = 6) writeonly buffer OutInst { int out_inst[]; };
layout(std430, binding = 7) writeonly buffer SegOut { uvec4 seg_out[]; };
layout(std430, binding = 8) writeonly buffer ImageOut { vec4 image_out[]; };
layout(push_constant) uniform P { uint nimages; uint min_points; } p;

shared vec3 red[gl_WorkGroupSize.x];

#include "centre_pack.glsl"

void main() {
  uint img = gl_WorkGroupID.x;
  if (img >= p.nimages) return;
  uint lid = gl_LocalInvocationID.x;
  uvec4 is = images[img].segs;
  uint s0 = is.x, ns = min(is.y, MAX_SEGS);
  precise vec3 acc = vec3(0.0);
  uint npts = 0u;
  for (uint j = 0u; j < ns; ++j) {
    uint s = s0 + j;
    if (kept[s] < p.min_points) continue;
    npts += kept[s];
    uint start = segs[s].a.x, cap = segs[s].a.y;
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
  vec3 offset = npts > 0u ? red[0] / float(npts) : vec3(0.0);
  uint out_pos = is.z;
  for (uint j = 0u; j < ns; ++j) {
    uint s = s0 + j;
    bool has = kept[s] >= p.min_points;
    if (lid == 0u) seg_out[s] = uvec4(out_pos, has ? kept[s] : 0u, has ? 1u : 0u, 0u);
    if (!has) continue;
    out_pos = pack_segment(s, out_pos, offset);
  }
  if (lid == 0u) image_out[img] = vec4(offset, float(npts));
}
