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


#include "centre_pack.glsl"

void main() {
  const uint s = gl_WorkGroupID.x;
  if (s >= p.nseg || seg_out[s].z == 0u) return;
  pack_segment(s, seg_out[s].x, image_out[segs[s].a.z].xyz);
}
