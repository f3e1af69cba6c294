#version 450
#extension GL_GOOGLE_include_directive : require
// Median distance filter, GPU schedule, pass 1: one workgroup per (segment, axis), three times
// median_filter.comp's workgroups: the axis's median of the points still kept (keep_in != 0
// among the first counts[segment] slots), numpy's median, by the same exact radix selection on
// order-preserving float bits; medians[4 segment + axis] = m, medians[4 segment + 3] = count
// before. Pass 2 (median_filter_apply.comp) tests every point at once.
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 8;

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 2) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 3) readonly buffer KeepIn { uint keep_in[]; };
layout(std430, binding = 4) writeonly buffer Medians { float medians[]; };
layout(push_constant) uniform P { uint nseg; } p;

#include "median_select.glsl"

void main() {
  const uint s = gl_WorkGroupID.x / 3u, a = gl_WorkGroupID.x - s * 3u;
  if (s >= p.nseg) return;
  uint lid = gl_LocalInvocationID.x;
  seg_start = segs[s].a.x;
  seg_cnt = min(counts[s], segs[s].a.y);
  if (lid == 0u) sh_count = 0u;
  barrier();
  uint mine = 0u;
  for (uint e = lid; e < seg_cnt; e += gl_WorkGroupSize.x) mine += keep_in[seg_start + e] != 0u ? 1u : 0u;
  atomicAdd(sh_count, mine);
  barrier();
  uint m = sh_count;
  const float v = m > 0u ? axis_median(a, m) : 0.0;
  if (lid == 0u) {
    medians[4u * s + a] = v;
    if (a == 0u) medians[4u * s + 3u] = float(m);
  }
}
