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

shared uint hist[256];
shared uint sh_k, sh_digit, sh_count, sh_min_gt, sh_le;

uint seg_start, seg_cnt;

float axis_of(vec4 q, uint a) { return a == 0u ? q.x : (a == 1u ? q.y : q.z); }

// k-th smallest (0-based) of axis a over live points, as order-preserving bits.
uint select_kth(uint a, uint k) {
  uint lid = gl_LocalInvocationID.x;
  uint prefix = 0u, mask = 0u;
  if (lid == 0u) sh_k = k;
  barrier();
  for (uint pass = 0u; pass < 4u; ++pass) {
    uint shift = 24u - 8u * pass;
    for (uint b = lid; b < 256u; b += gl_WorkGroupSize.x) hist[b] = 0u;
    barrier();
    for (uint e = lid; e < seg_cnt; e += gl_WorkGroupSize.x) {
      uint i = seg_start + e;
      if (keep_in[i] == 0u) continue;
      uint u = float_order(axis_of(pts[i], a));
      if ((u & mask) == prefix) atomicAdd(hist[(u >> shift) & 255u], 1u);
    }
    barrier();
    if (lid == 0u) {
      uint kk = sh_k, cum = 0u, digit = 255u;
      for (uint b = 0u; b < 256u; ++b) {
        if (cum + hist[b] > kk) { digit = b; break; }
        cum += hist[b];
      }
      sh_k = kk - cum;
      sh_digit = digit;
    }
    barrier();
    prefix |= sh_digit << shift;
    mask |= 255u << shift;
    barrier();
  }
  return prefix;
}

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
  float v = 0.0;
  if (m > 0u) {
    uint k = (m - 1u) / 2u;
    uint lo = select_kth(a, k);
    v = float_unorder(lo);
    if ((m & 1u) == 0u) {
      // the next order statistic: lo again if it repeats, else the smallest value above lo
      if (lid == 0u) { sh_le = 0u; sh_min_gt = 0xffffffffu; }
      barrier();
      uint le = 0u, mgt = 0xffffffffu;
      for (uint e = lid; e < seg_cnt; e += gl_WorkGroupSize.x) {
        uint i = seg_start + e;
        if (keep_in[i] == 0u) continue;
        uint u = float_order(axis_of(pts[i], a));
        if (u <= lo) ++le; else mgt = min(mgt, u);
      }
      atomicAdd(sh_le, le);
      atomicMin(sh_min_gt, mgt);
      barrier();
      uint hi = sh_le >= k + 2u ? lo : sh_min_gt;
      precise float sum = v + float_unorder(hi);
      v = sum * 0.5;
    }
  }
  if (lid == 0u) {
    medians[4u * s + a] = v;
    if (a == 0u) medians[4u * s + 3u] = float(m);
  }
}
