// The body of sparse_conv_gather.comp (x read 4 channels at a time, X4) and
// sparse_conv_gather_x1.comp (one channel at a time, for a CIN that is no multiple of 4): the
// GPU schedule of SparseConv. One dispatch per kernel offset k over its pair list (built by
// sparse_conv_pairs.comp, as the offset schedule's), each workgroup one tile of BM list entries
// x BN output channels, as a shared-memory tiled GEMM: the entries' input rows x[nbr[o, k]]
// gathered into shared memory in BK-channel slabs (consecutive invocations read consecutive
// 16-byte pieces of a row), W_k's slab beside them (coalesced rows of W), each invocation RM
// rows x one vec4 of output channels; the tile is then added to its output rows (scatter-add).
// Only present neighbours are multiplied, up to the last tile of each list (kernels/sparse/sparse_conv.h,
// CountMacs). An output appears once in a list, so no two invocations write one row. The offsets
// take turns over p.slabs accumulators (out and up to two partial sums, bound at 5 in turn), so
// that consecutive dispatches touch different buffers and share one barrier; each accumulator's
// offsets add in order, so the sums do not depend on a list's order. The last dispatch
// (p.final != 0) takes every output row (its offset is the centre; a missing neighbour
// contributes zero) and writes act(out + partials + b + W_k^T x).
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint BM = 32;   // list entries per tile
layout(constant_id = 2) const uint CIN = 16;
layout(constant_id = 3) const uint COUT = 16;
layout(constant_id = 4) const uint KV = 27;
layout(constant_id = 5) const uint RELU = 1;
layout(constant_id = 6) const uint BN = 16;   // output channels per tile: a multiple of 4 dividing COUT
layout(constant_id = 7) const uint RM = 1;    // tile rows per invocation: WG = BM / RM * BN / 4
layout(constant_id = 8) const uint BK = 16;   // input channels per slab, dividing CIN (a multiple of 4 with X4)
const uint CG = COUT / 4u, TN = BN / 4u, PAD = 1u;

#ifdef X1
layout(std430, binding = 0) readonly buffer X { float x[]; };
#else
layout(std430, binding = 0) readonly buffer X { vec4 x[]; };
#endif
layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 2) readonly buffer W { vec4 w[]; };                   // [KV, CIN, COUT / 4]
layout(std430, binding = 3) readonly buffer Lists { uint list[]; };            // [KV, max_out]
layout(std430, binding = 4) readonly buffer ListCounts { uint list_count[]; };  // [KV]
layout(std430, binding = 5) buffer Out { vec4 o[]; };
layout(std430, binding = 6) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 7) readonly buffer B { vec4 bias[]; };
layout(std430, binding = 8) readonly buffer Partial1 { vec4 q1[]; };  // read by the last dispatch
layout(std430, binding = 9) readonly buffer Partial2 { vec4 q2[]; };  // when p.slabs is 2 and 3
layout(push_constant) uniform P { uint k, max_out, out_slot, final, slabs; } p;

shared uint in_row[BM], out_row[BM];  // each tile entry's gathered row and output row (EMPTY: none)
// The slab k-major, a row padded by one float: a warp's transposing stores (consecutive channels
// of one row) fall in different banks.
shared float Xs[BK * (BM + PAD)];
shared vec4 Ws[BK * TN];  // [channel][vec4 of output channels]

void main() {
  const uint WG = gl_WorkGroupSize.x, tid = gl_LocalInvocationID.x;
  const bool last = p.final != 0u;
  const uint n = min(last ? counts[p.out_slot] : list_count[p.k], p.max_out);
  const uint tiles_n = CG / TN, grp = sp_group(), i0 = (grp / tiles_n) * BM, g0 = (grp % tiles_n) * TN;
  if (i0 >= n) return;  // the whole workgroup: no barrier is left waiting
  const uint tm = tid / TN, tn = tid % TN;
  for (uint e = tid; e < BM; e += WG) {  // bounded: BM / WG iterations
    uint orow = EMPTY, j = EMPTY;
    if (i0 + e < n) {
      orow = last ? i0 + e : list[p.k * p.max_out + i0 + e];
      j = nbr[orow * KV + p.k];
    }
    out_row[e] = orow;
    in_row[e] = j;
  }
  barrier();
  vec4 acc[RM];
  [[unroll]] for (uint r = 0; r < RM; ++r) acc[r] = vec4(0.0);
  for (uint c0 = 0; c0 < CIN; c0 += BK) {  // CIN / BK slabs
#ifdef X1
    for (uint e = tid; e < BM * BK; e += WG) {  // bounded: BM * BK / WG iterations
      const uint r = e / BK, c = e % BK, j = in_row[r];
      Xs[c * (BM + PAD) + r] = j != EMPTY ? x[j * CIN + c0 + c] : 0.0;
    }
#else
    for (uint e = tid; e < BM * (BK / 4u); e += WG) {  // bounded: BM * BK / (4 WG) iterations
      const uint r = e / (BK / 4u), q = e % (BK / 4u), j = in_row[r];
      const vec4 v = j != EMPTY ? x[j * (CIN / 4u) + c0 / 4u + q] : vec4(0.0);
      Xs[(4u * q) * (BM + PAD) + r] = v.x;
      Xs[(4u * q + 1u) * (BM + PAD) + r] = v.y;
      Xs[(4u * q + 2u) * (BM + PAD) + r] = v.z;
      Xs[(4u * q + 3u) * (BM + PAD) + r] = v.w;
    }
#endif
    for (uint e = tid; e < BK * TN; e += WG) {  // bounded: BK * TN / WG iterations
      const uint c = e / TN, g = e % TN;
      Ws[e] = w[(p.k * CIN + c0 + c) * CG + g0 + g];
    }
    barrier();
    [[unroll]] for (uint c = 0; c < BK; ++c) {
      const vec4 wv = Ws[c * TN + tn];
      [[unroll]] for (uint r = 0; r < RM; ++r) acc[r] = fma(vec4(Xs[c * (BM + PAD) + tm * RM + r]), wv, acc[r]);
    }
    barrier();
  }
  [[unroll]] for (uint r = 0; r < RM; ++r) {
    const uint orow = out_row[tm * RM + r];
    if (orow == EMPTY) continue;
    const uint at = orow * CG + g0 + tn;
    vec4 v = o[at] + acc[r];
    if (last && p.slabs > 1u) v += q1[at];
    if (last && p.slabs > 2u) v += q2[at];
    o[at] = !last ? v : RELU != 0u ? max(v + bias[g0 + tn], vec4(0.0)) : v + bias[g0 + tn];
  }
}
