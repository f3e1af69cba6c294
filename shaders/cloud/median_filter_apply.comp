#version 450
#extension GL_GOOGLE_include_directive : require
// Median distance filter, GPU schedule, pass 2: every slot at once against its segment's median
// (median_filter_select.comp): keep_out = keep_in and ((dx^2 + dy^2) + dz^2 <= r2) with
// d = p - m among the first counts[segment] slots, 0 past them; kept[segment] (zeroed
// beforehand) counts the points kept, by atomicAdd.
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 4;

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer SegOf { uint seg_of[]; };
layout(std430, binding = 2) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 3) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 4) readonly buffer KeepIn { uint keep_in[]; };
layout(std430, binding = 5) readonly buffer Medians { vec4 medians[]; };
layout(std430, binding = 6) writeonly buffer KeepOut { uint keep_out[]; };
layout(std430, binding = 7) buffer Kept { uint kept[]; };
layout(push_constant) uniform P { uint n; float r2; } p;

void main() {
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint i = strided_index(k, PER);
    if (i >= p.n) continue;
    const uint s = seg_of[i];
    if (s == 0xffffffffu) continue;  // a slot of no segment
    const uint e = i - segs[s].a.x;
    uint kv = 0u;
    if (e < min(counts[s], segs[s].a.y) && keep_in[i] != 0u) {
      const vec3 med = medians[s].xyz, q = pts[i].xyz;
      precise float dx = q.x - med.x, dy = q.y - med.y, dz = q.z - med.z;
      precise float d2 = dx * dx;
      d2 = d2 + dy * dy;
      d2 = d2 + dz * dz;
      kv = d2 <= p.r2 ? 1u : 0u;
    }
    keep_out[i] = kv;
    if (kv != 0u) atomicAdd(kept[s], 1u);
  }
}
