#version 450
#extension GL_GOOGLE_include_directive : require
// Centre, GPU schedule, pass 3: one workgroup per segment with a cloud: its kept points minus
// its image's offset, packed in slot order from seg_out's first slot, with its mask id.
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 8;

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 2) readonly buffer Keep { uint keep[]; };
layout(std430, binding = 3) readonly buffer SegOut { uvec4 seg_out[]; };
layout(std430, binding = 4) readonly buffer ImageOut { vec4 image_out[]; };
layout(std430, binding = 5) writeonly buffer OutPts { vec4 outp[]; };
layout(std430, binding = 6) writeonly buffer OutInst { int out_inst[]; };
layout(push_constant) uniform P { uint nseg; } p;

shared uint scan[gl_WorkGroupSize.x];

void main() {
  const uint s = gl_WorkGroupID.x, lid = gl_LocalInvocationID.x;
  if (s >= p.nseg || seg_out[s].z == 0u) return;
  const uint start = segs[s].a.x, cap = segs[s].a.y;
  const int id = int(segs[s].b.y);
  const vec3 offset = image_out[segs[s].a.z].xyz;
  uint out_pos = seg_out[s].x;
  const uint round_size = gl_WorkGroupSize.x * PER;
  const uint rounds = (cap + round_size - 1u) / round_size;
  for (uint r = 0u; r < rounds; ++r) {
    const uint first = r * round_size + lid * PER;
    uint mine = 0u;
    [[unroll]] for (uint k = 0; k < PER; ++k)
      if (first + k < cap && keep[start + first + k] != 0u) ++mine;
    scan[lid] = mine;
    barrier();
    for (uint off = 1u; off < gl_WorkGroupSize.x; off <<= 1u) {
      uint v = lid >= off ? scan[lid - off] : 0u;
      barrier();
      scan[lid] += v;
      barrier();
    }
    uint pos = out_pos + scan[lid] - mine;
    const uint round_total = scan[gl_WorkGroupSize.x - 1u];
    [[unroll]] for (uint k = 0; k < PER; ++k) {
      const uint e = first + k;
      if (e < cap && keep[start + e] != 0u) {
        precise vec3 c = pts[start + e].xyz - offset;
        outp[pos] = vec4(c, 1.0);
        out_inst[pos] = id;
        ++pos;
      }
    }
    out_pos += round_total;
    barrier();
  }
}
