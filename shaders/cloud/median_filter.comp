#version 450
#extension GL_GOOGLE_include_directive : require
// Median distance filter, one workgroup per segment: the per-axis median m of the points still
// kept (keep_in != 0 among the first counts[segment] slots) - numpy's median, the mean of the
// two middle values for an even count - by exact radix selection on order-preserving float
// bits; then keep_out = keep_in and ((dx^2 + dy^2) + dz^2 <= r2) with d = p - m.
// kept[segment] = points kept, medians[segment] = (m, count before).
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 8;

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 2) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 3) readonly buffer KeepIn { uint keep_in[]; };
layout(std430, binding = 4) writeonly buffer KeepOut { uint keep_out[]; };
layout(std430, binding = 5) writeonly buffer Kept { uint kept[]; };
layout(std430, binding = 6) writeonly buffer Medians { vec4 medians[]; };
layout(push_constant) uniform P { uint nseg; float r2; } p;

#include "median_select.glsl"

void main() {
  uint s = gl_WorkGroupID.x;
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
  vec3 med = vec3(0.0);
  for (uint a = 0u; a < 3u; ++a) {
    if (m == 0u) break;
    const float v = axis_median(a, m);
    if (a == 0u) med.x = v; else if (a == 1u) med.y = v; else med.z = v;
  }
  if (lid == 0u) sh_count = 0u;
  barrier();
  uint kc = 0u;
  for (uint e = lid; e < segs[s].a.y; e += gl_WorkGroupSize.x) {
    uint i = seg_start + e;
    uint kv = 0u;
    if (e < seg_cnt && keep_in[i] != 0u) {
      vec3 q = pts[i].xyz;
      precise float dx = q.x - med.x, dy = q.y - med.y, dz = q.z - med.z;
      precise float d2 = dx * dx;
      d2 = d2 + dy * dy;
      d2 = d2 + dz * dz;
      kv = d2 <= p.r2 ? 1u : 0u;
    }
    keep_out[i] = kv;
    kc += kv;
  }
  atomicAdd(sh_count, kc);
  barrier();
  if (lid == 0u) {
    kept[s] = sh_count;
    medians[s] = vec4(med, float(m));
  }
}
