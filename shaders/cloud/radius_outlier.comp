#version 450
#extension GL_GOOGLE_include_directive : require
// Radius outlier removal with pcl::RadiusOutlierRemoval's rule: a point is kept when at least
// min_pts + 1 points of its segment, itself included, lie at squared distance <= r2, the
// squared distance computed as FLANN's L2_Simple does ((dx^2 + dy^2) + dz^2, float, no fused
// multiply-add) and r2 the largest float not above radius^2 in double. Slots at or beyond
// counts[segment] get keep = 0.
//
// On a hash grid, so the cost grows with the points, not their square: cells a little larger
// than the radius (every counted pair lies in the same or an adjacent cell), one table per
// segment (the layout's table region, >= 2x its slots, so probing always ends). A table slot
// holds (representative point, head of the cell's point list); the key is recomputed from the
// representative, so inserts need only 32-bit atomics.
// MODE 0 (insert): each live point claims or finds its cell and pushes itself on its list.
// MODE 1 (count): each live point walks the lists of the 27 cells around it, its own first,
// skipping a cell whose box lies beyond the radius, and stops once `need` is reached. Lists are
// built by atomics in any order; counts do not depend on it.
// The skip is conservative: cells are 1.01 radii, so the radius is 0.990 cells and the test
// against 1.0 cell leaves 1% of the radius for float error in the cell coordinates (an ulp
// of |q| / cell, ~6e-8 |q|: exact for coordinates under ~300 m).
#include "common.glsl"
#include "cloud.glsl"

layout(constant_id = 1) const uint PER = 4;
layout(constant_id = 2) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Segs { CloudSegment segs[]; };
layout(std430, binding = 1) readonly buffer SegOf { uint seg_of[]; };
layout(std430, binding = 2) readonly buffer Pts { vec4 pts[]; };
layout(std430, binding = 3) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 4) buffer Cells { uint cells[]; };  // 2 per table slot: rep, head
layout(std430, binding = 5) buffer Next { uint next[]; };    // per slot: next point of its cell
layout(std430, binding = 6) writeonly buffer Keep { uint keep[]; };
layout(push_constant) uniform P { uint n; float r2; uint need; float inv; } p;

const uint NONE = 0xffffffffu;

// Position in cell units, clamped so that absurd coordinates cannot overflow the int conversion.
vec3 cell_pos(vec3 q) {
  precise vec3 t = clamp(q * p.inv, vec3(-1.0e9), vec3(1.0e9));
  return t;
}
ivec3 cell_of(vec3 q) { return ivec3(floor(cell_pos(q))); }

uint cell_hash(ivec3 c) {
  uint h = uint(c.x) * 0x9E3779B1u;
  h ^= uint(c.y) * 0x85EBCA77u;
  h = (h << 13) | (h >> 19);
  h ^= uint(c.z) * 0xC2B2AE3Du;
  h ^= h >> 16; h *= 0x85EBCA6Bu;
  h ^= h >> 13;
  return h;
}

// Table slot of cell c in segment s (claimed when `claim` and absent), or NONE.
uint find_cell(ivec3 c, uint toff, uint tsize, uint me, bool claim) {
  uint h = cell_hash(c) & (tsize - 1u);
  for (uint probe = 0u; probe < tsize; ++probe) {
    const uint slot = toff + ((h + probe) & (tsize - 1u));
    uint rep = claim ? atomicCompSwap(cells[2u * slot], NONE, me) : cells[2u * slot];
    if (rep == NONE) return claim ? slot : NONE;
    if (cell_of(pts[rep].xyz) == c) return slot;
  }
  return NONE;
}

void main() {
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint i = strided_index(k, PER);
    if (i >= p.n) continue;
    const uint s = seg_of[i];
    const uint start = segs[s].a.x, cap = segs[s].a.y;
    const uint toff = segs[s].a.w, tsize = segs[s].b.x;
    const uint cnt = min(counts[s], cap);
    const bool live = i - start < cnt;
    if (MODE == 0u) {
      if (!live) continue;
      const uint slot = find_cell(cell_of(pts[i].xyz), toff, tsize, i, true);
      if (slot != NONE) next[i] = atomicExchange(cells[2u * slot + 1u], i);
      continue;
    }
    uint kept = 0u;
    if (live) {
      const vec3 q = pts[i].xyz;
      const vec3 t = cell_pos(q);
      const ivec3 c = ivec3(floor(t));
      const vec3 f = t - floor(t);
      uint n = 0u, steps = 0u;
      for (uint o = 0u; o < 27u && n < p.need; ++o) {
        const uint oo = (o + 13u) % 27u;  // own cell (13) first
        const ivec3 d = ivec3(int(oo % 3u) - 1, int((oo / 3u) % 3u) - 1, int(oo / 9u) - 1);
        const vec3 gap = mix(mix(vec3(0.0), 1.0 - f, greaterThan(d, ivec3(0))), f, lessThan(d, ivec3(0)));
        if (dot(gap, gap) > 1.0) continue;
        const uint slot = find_cell(c + d, toff, tsize, i, false);
        if (slot == NONE) continue;
        // every list together holds cnt points, so `steps` bounds the walk
        for (uint j = cells[2u * slot + 1u]; j != NONE && steps < cnt && n < p.need; j = next[j], ++steps) {
          const vec3 v = pts[j].xyz;
          precise float dx = q.x - v.x, dy = q.y - v.y, dz = q.z - v.z;
          precise float d2 = dx * dx;
          d2 = d2 + dy * dy;
          d2 = d2 + dz * dz;
          n += d2 <= p.r2 ? 1u : 0u;
        }
      }
      kept = n >= p.need ? 1u : 0u;
    }
    keep[i] = kept;
  }
}
