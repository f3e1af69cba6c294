#version 450
#extension GL_GOOGLE_include_directive : require
// RowGrid (kernels/sparse/row_grid.h): the workgroup counts of dispatches over rows only the device
// counts. Entry i: rows = min(counts[p.slot0 + i], p.max_rows), threads = ceil(rows * mul / div)
// * tiles, groups = ceil(threads / per_group), written as VkDispatchIndirectCommand (x, y, 1)
// at args[p.entry0 + i], split as SplitGroups does (x at most 65535; sp_group() flattens it).
#include "common.glsl"
#include "sparse.glsl"

layout(std430, binding = 0) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 1) writeonly buffer Args { uint args[]; };  // [entries, 3]
layout(push_constant) uniform P { uint slot0, entries, entry0, max_rows, mul, div, tiles, per_group; } p;

void main() {
  const uint i = sp_tid();
  if (i >= p.entries) return;
  const uint rows = min(counts[p.slot0 + i], p.max_rows);
  const uint groups = ((rows * p.mul + p.div - 1u) / p.div * p.tiles + p.per_group - 1u) / p.per_group;
  const uint x = min(groups, 65535u), e = 3u * (p.entry0 + i);
  args[e] = x;
  args[e + 1u] = x == 0u ? 0u : (groups + x - 1u) / x;
  args[e + 2u] = 1u;
}
