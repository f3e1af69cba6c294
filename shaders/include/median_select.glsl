// The median distance filter's exact median, shared by median_filter.comp (a workgroup per
// segment) and median_filter_select.comp (a workgroup per segment and axis): radix selection on
// order-preserving float bits over the live points (keep_in != 0) of slots
// [seg_start, seg_start + seg_cnt), numpy's median for an even count (the mean of the two middle
// values). The includer declares pts and keep_in and sets seg_start / seg_cnt.
#ifndef POMONA_MEDIAN_SELECT_GLSL
#define POMONA_MEDIAN_SELECT_GLSL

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

// The median of axis a over the m live points (m > 0).
float axis_median(uint a, uint m) {
  uint lid = gl_LocalInvocationID.x;
  uint k = (m - 1u) / 2u;
  uint lo = select_kth(a, k);
  float v = float_unorder(lo);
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
    barrier();
  }
  return v;
}

#endif
