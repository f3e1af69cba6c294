#version 450
#extension GL_GOOGLE_include_directive : require
// Centre, GPU schedule, pass 2: one invocation per image: the offset, the mean of the kept
// points of its segments with kept >= min_points (their sums from centre_sums.comp, added in
// segment order), and each segment's output: seg_out = (first output slot, points, has cloud,
// 0), packed from the image's first slot in segment order; image_out = (offset, points).
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint MAX_SEGS = 4096;

layout(std430, binding = 0) readonly buffer Images { CloudImage images[]; };
layout(std430, binding = 1) readonly buffer Kept { uint kept[]; };
layout(std430, binding = 2) readonly buffer SegSum { vec4 seg_sum[]; };
layout(std430, binding = 3) writeonly buffer SegOut { uvec4 seg_out[]; };
layout(std430, binding = 4) writeonly buffer ImageOut { vec4 image_out[]; };
layout(push_constant) uniform P { uint nimages; uint min_points; } p;

void main() {
  const uint img = gl_GlobalInvocationID.x;
  if (img >= p.nimages) return;
  const uvec4 is = images[img].segs;
  const uint s0 = is.x, ns = min(is.y, MAX_SEGS);
  precise vec3 sum = vec3(0.0);
  uint npts = 0u;
  for (uint j = 0u; j < ns; ++j)
    if (kept[s0 + j] >= p.min_points) {
      sum += seg_sum[s0 + j].xyz;
      npts += kept[s0 + j];
    }
  uint out_pos = is.z;
  for (uint j = 0u; j < ns; ++j) {
    const uint s = s0 + j;
    const bool has = kept[s] >= p.min_points;
    seg_out[s] = uvec4(out_pos, has ? kept[s] : 0u, has ? 1u : 0u, 0u);
    if (has) out_pos += kept[s];
  }
  image_out[img] = vec4(npts > 0u ? sum / float(npts) : vec3(0.0), float(npts));
}
