// The voxel grid's output rule, shared by voxel_compact.comp and its GPU schedule
// (voxel_compact_count / _write): a slot emits when it is its voxel's leader (the slot the
// insert pass kept in the table: its lowest), or, in a segment whose index range overflows
// int32, when it is live (copied through unchanged, as PCL does). The includer declares pts,
// bmin, bmax, tkey, tacc and slot_of. Centroid = (floor(p * inv) + mean fixed-point offset) *
// leaf: the host's leaf size, not a division by inv (which Vulkan may round by 2.5 ulp); the
// mean divides by the voxel's count, the one division left (voxel_grid_native.cpp does the same).
#ifndef POMONA_VOXEL_EMIT_GLSL
#define POMONA_VOXEL_EMIT_GLSL

const float VOXEL_FIX = 524288.0;

bool segment_copies(uint s, float inv) {
  vec3 mn = vec3(float_unorder(bmin[4 * s]), float_unorder(bmin[4 * s + 1]), float_unorder(bmin[4 * s + 2]));
  vec3 mx = vec3(float_unorder(bmax[4 * s]), float_unorder(bmax[4 * s + 1]), float_unorder(bmax[4 * s + 2]));
  return bmin[4 * s] != 0xffffffffu && voxel_overflow(mn, mx, inv);
}

bool emits(uint i, bool copy) {
  bool live = pts[i].w != 0.0;
  uint sl = slot_of[i];
  return copy ? live : (live && sl != 0xffffffffu && tkey[2u * sl + 1u] == i);
}

vec4 emitted(uint i, bool copy, float inv, float leaf) {
  vec4 q = pts[i];
  if (copy) return vec4(q.xyz, 1.0);
  uint sl = slot_of[i];
  float c = float(tacc[4u * sl]);
  vec3 f = floor(q.xyz * inv);
  precise vec3 sum = vec3(float(tacc[4u * sl + 1u]), float(tacc[4u * sl + 2u]), float(tacc[4u * sl + 3u]));
  precise vec3 cen = (f + sum * (1.0 / VOXEL_FIX) / c) * leaf;  // 1 / VOXEL_FIX: a power of two, exact
  return vec4(cen, 1.0);
}

#endif
