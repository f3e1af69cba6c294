#version 450
#extension GL_GOOGLE_include_directive : require
// Voxel grid, pass 3: one workgroup per segment writes one centroid per voxel, in the order
// of each voxel's leader (its lowest slot), to the segment's first slots of `outp`, and the
// voxel count to counts[segment]. Centroid = (floor(p * inv) + mean fixed-point offset) * leaf:
// the host's leaf size, not a division by inv (which Vulkan may round by 2.5 ulp); the mean
// divides by the voxel's count, the one division left (kernels/cloud/voxel_grid_native.cpp does the same).
// A segment whose index range overflows int32 is copied through unchanged, as PCL does.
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

shared uint scan[gl_WorkGroupSize.x];

const float FIX = 524288.0;

void main() {
  uint s = gl_WorkGroupID.x;
  if (s >= p.nseg) return;
  uint start = segs[s].a.x, cap = segs[s].a.y;
  vec3 mn = vec3(float_unorder(bmin[4 * s]), float_unorder(bmin[4 * s + 1]), float_unorder(bmin[4 * s + 2]));
  vec3 mx = vec3(float_unorder(bmax[4 * s]), float_unorder(bmax[4 * s + 1]), float_unorder(bmax[4 * s + 2]));
  bool any_live = bmin[4 * s] != 0xffffffffu;
  bool copy = any_live && voxel_overflow(mn, mx, p.inv);
  uint lid = gl_LocalInvocationID.x;
  uint total = 0u;
  uint round_size = gl_WorkGroupSize.x * PER;
  uint rounds = (cap + round_size - 1u) / round_size;
  for (uint r = 0u; r < rounds; ++r) {
    uint first = r * round_size + lid * PER;
    uint mine = 0u;
    [[unroll]] for (uint k = 0; k < PER; ++k) {
      uint e = first + k;
      if (e >= cap) continue;
      uint i = start + e;
      bool live = pts[i].w != 0.0;
      uint sl = slot_of[i];
      bool emit = copy ? live : (live && sl != 0xffffffffu && tkey[2u * sl + 1u] == i);
      mine += emit ? 1u : 0u;
    }
    scan[lid] = mine;
    barrier();
    for (uint off = 1u; off < gl_WorkGroupSize.x; off <<= 1u) {
      uint v = lid >= off ? scan[lid - off] : 0u;
      barrier();
      scan[lid] += v;
      barrier();
    }
    uint pos = total + scan[lid] - mine;
    uint round_total = scan[gl_WorkGroupSize.x - 1u];
    [[unroll]] for (uint k = 0; k < PER; ++k) {
      uint e = first + k;
      if (e >= cap) continue;
      uint i = start + e;
      vec4 q = pts[i];
      bool live = q.w != 0.0;
      uint sl = slot_of[i];
      if (copy) {
        if (live) outp[start + pos++] = vec4(q.xyz, 1.0);
      } else if (live && sl != 0xffffffffu && tkey[2u * sl + 1u] == i) {
        float c = float(tacc[4u * sl]);
        vec3 f = floor(q.xyz * p.inv);
        precise vec3 sum = vec3(float(tacc[4u * sl + 1u]), float(tacc[4u * sl + 2u]), float(tacc[4u * sl + 3u]));
        precise vec3 cen = (f + sum * (1.0 / FIX) / c) * p.leaf;  // 1 / FIX: a power of two, exact
        outp[start + pos++] = vec4(cen, 1.0);
      }
    }
    total += round_total;
    barrier();
  }
  if (lid == 0u) counts[s] = total;
}
