#version 450
#extension GL_GOOGLE_include_directive : require
// census_sgm, pass 2: one path direction of semi-global matching (kernels/stereo/census_sgm.h),
// one workgroup per scanline, DPI consecutive disparities per invocation. Along the scanline,
// C = AD-census (kernels/stereo/census_sgm.h); L(p, k) = C(p, k) + min(L(p-r, k), L(p-r, k+-1) + P1,
// m + P2') - m, m = min_j L(p-r, j), P2' = max(P1, P2 * 8 / (8 + |I(p) - I(p-r)|)) (adaptive_p2), with
// the neighbours' L and m handed over in shared memory (three buffers in rotation: one barrier a
// step). dir 0 (left->right) writes the strip's sums, the others add to them; the sums are
// uint16 pairs [row - first][x][k / 2].
//   dir 0: rows, +x   1: rows, -x   2: columns, +y   3: diagonals, +x +y   4: diagonals, -x +y
// Vertical and diagonal paths start at row `warm`, above the strip's first output row.
#include "common.glsl"

layout(constant_id = 1) const uint DPI = 8;  // even

layout(std430, binding = 0) readonly buffer Left { uint codes_l[]; };
layout(std430, binding = 1) readonly buffer Right { uint codes_r[]; };
layout(std430, binding = 2) readonly buffer ImgL { uint img_l[]; };  // bytes, four a word
layout(std430, binding = 3) readonly buffer ImgR { uint img_r[]; };
layout(std430, binding = 4) buffer Sums { uint sums[]; };
layout(push_constant) uniform P { uint w, h, d, p1, p2, dir, warm, first, rows, ad_cap, adaptive_p2; } p;

uint byte_at(uint word, uint i) { return (word >> ((i & 3u) * 8u)) & 255u; }

const uint BIG = 0x1fffu;
const uint CENSUS_BITS = 31u;
const uint STRIDE = gl_WorkGroupSize.x * DPI + 2u;  // a disparity k at index k + 1, guards at 0 and D + 1

shared uint lsh[3u * STRIDE];
shared uint shmin[3];

void main() {
  const uint lid = gl_LocalInvocationID.x, sl = gl_WorkGroupID.x;
  const uint end = p.first + p.rows, strip_h = end - p.warm;
  int x, y, dx, dy;
  uint n;
  if (p.dir < 2u) {
    if (sl >= p.rows) return;
    y = int(p.first + sl);
    x = p.dir == 0u ? 0 : int(p.w) - 1;
    dx = p.dir == 0u ? 1 : -1, dy = 0;
    n = p.w;
  } else if (p.dir == 2u) {
    if (sl >= p.w) return;
    x = int(sl), y = int(p.warm), dx = 0, dy = 1;
    n = strip_h;
  } else {
    if (sl >= p.w + strip_h - 1u) return;
    const bool top = sl < p.w;
    dx = p.dir == 3u ? 1 : -1, dy = 1;
    const uint along = top ? sl : 0u;  // start column offset from the entering side
    x = dx > 0 ? int(along) : int(p.w) - 1 - int(along);
    y = int(p.warm + (top ? 0u : sl - p.w + 1u));
    n = min(p.w - along, end - uint(y));
  }
  const uint d0 = lid * DPI;
  for (uint e = lid; e < 3u * STRIDE; e += gl_WorkGroupSize.x) lsh[e] = BIG;
  if (lid < 3u) shmin[lid] = 0xffffu;
  barrier();
  uint lp[DPI];
  uint il_prev = 0u;
  [[unroll]] for (uint j = 0; j < DPI; ++j) lp[j] = 0u;
  for (uint i = 0u; i < n; ++i) {
    const uint b = i % 3u, prev = (i + 2u) % 3u, next = (i + 1u) % 3u;
    const uint px = uint(x), py = uint(y);
    const uint cl = codes_l[py * p.w + px];
    const uint il = byte_at(img_l[(py * p.w + px) >> 2u], py * p.w + px);
    const uint m = shmin[prev];
    const uint p2 = p.adaptive_p2 != 0u ? max(p.p1, p.p2 * 8u / (8u + uint(abs(int(il) - int(il_prev))))) : p.p2;
    uint local_min = 0xffffu;
    uint ln[DPI];
    [[unroll]] for (uint j = 0; j < DPI; ++j) {
      const uint k = d0 + j;
      ln[j] = 0u;
      if (k >= p.d) continue;
      uint c = CENSUS_BITS + p.ad_cap / 4u;
      if (k <= px) {
        const uint ri = py * p.w + px - k;
        const uint ir = byte_at(img_r[ri >> 2u], ri);
        c = uint(bitCount(cl ^ codes_r[ri])) + min(uint(abs(int(il) - int(ir))), p.ad_cap) / 4u;
      }
      uint v = c;
      if (i > 0u) {
        const uint nb = min(lsh[prev * STRIDE + k], lsh[prev * STRIDE + k + 2u]) + p.p1;
        v = c + min(min(lp[j], nb), m + p2) - m;
      }
      ln[j] = v;
      lsh[b * STRIDE + k + 1u] = v;
      local_min = min(local_min, v);
    }
    if (lid == 0u) shmin[next] = 0xffffu;
    atomicMin(shmin[b], local_min);
    if (py >= p.first) {
      const uint base = ((py - p.first) * p.w + px) * ((p.d + 1u) / 2u);
      [[unroll]] for (uint j = 0; j < DPI; j += 2u) {
        const uint k = d0 + j;
        if (k >= p.d) continue;
        const uint v = ln[j] | (ln[j + 1u] << 16u);
        const uint at = base + k / 2u;
        sums[at] = p.dir == 0u ? v : sums[at] + v;
      }
    }
    [[unroll]] for (uint j = 0; j < DPI; ++j) lp[j] = ln[j];
    il_prev = il;
    x += dx, y += dy;
    barrier();
  }
}
