#version 450
#extension GL_GOOGLE_include_directive : require
// Order-preserving stream compaction (exclusive prefix sum of 0/1 flags), three passes:
// MODE 0: per-block flag sums; MODE 1: one workgroup scans the block sums and stores the total
// in counts[out_slot]; MODE 2: every kept element i moves to its rank: coordinates, C feature
// floats (C may be 0) and ranks[i] (EMPTY where dropped). A block is WG*PER elements and each
// invocation owns PER consecutive ones. n = counts[in_slot], or p.n when in_slot is EMPTY.
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint PER = 16;
layout(constant_id = 2) const uint MODE = 0;
layout(constant_id = 3) const uint C = 0;

layout(std430, binding = 0) readonly buffer Flags { uint flags[]; };
layout(std430, binding = 1) buffer Blocks { uint blocks[]; };
layout(std430, binding = 2) buffer Counts { uint counts[]; };
layout(std430, binding = 3) readonly buffer SrcC { ivec4 src_c[]; };
layout(std430, binding = 4) writeonly buffer DstC { ivec4 dst_c[]; };
layout(std430, binding = 5) readonly buffer SrcF { float src_f[]; };
layout(std430, binding = 6) writeonly buffer DstF { float dst_f[]; };
layout(std430, binding = 7) writeonly buffer Ranks { uint ranks[]; };
layout(push_constant) uniform P { uint in_slot, out_slot, n, nblocks; } p;

#include "workgroup_scan.glsl"

void main() {
  const uint n = p.in_slot == EMPTY ? p.n : counts[p.in_slot];
  const uint t = gl_LocalInvocationID.x;
  if (MODE == 1u) {
    const uint per = (p.nblocks + gl_WorkGroupSize.x - 1u) / gl_WorkGroupSize.x;
    const uint b0 = min(t * per, p.nblocks), b1 = min(b0 + per, p.nblocks);
    uint sum = 0u;
    for (uint b = b0; b < b1; ++b) sum += blocks[b];
    uint total;
    uint run = workgroup_scan(sum, total);
    for (uint b = b0; b < b1; ++b) {
      const uint v = blocks[b];
      blocks[b] = run;
      run += v;
    }
    if (t == 0u) counts[p.out_slot] = total;
    return;
  }
  // A split grid (x <= 65535) rounds up past nblocks: the extra workgroups own no block.
  // Uniform per workgroup, so returning before the barriers in group_scan is legal.
  if (sp_group() >= p.nblocks) return;
  const uint base = (sp_group() * gl_WorkGroupSize.x + t) * PER;
  uint local = 0u;
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint i = base + k;
    if (i < n && flags[i] != 0u) ++local;
  }
  uint total;
  uint rank = workgroup_scan(local, total);
  if (MODE == 0u) {
    if (t == 0u) blocks[sp_group()] = total;
    return;
  }
  rank += blocks[sp_group()];
  [[unroll]] for (uint k = 0; k < PER; ++k) {
    const uint i = base + k;
    if (i >= n) break;
    if (flags[i] != 0u) {
      dst_c[rank] = src_c[i];
      for (uint c = 0; c < C; ++c) dst_f[rank * C + c] = src_f[i * C + c];
      ranks[i] = rank;
      ++rank;
    } else {
      ranks[i] = EMPTY;
    }
  }
}
