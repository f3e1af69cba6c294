// Centre's packing of one segment with a cloud, shared by centre.comp (a workgroup per image)
// and centre_pack.comp (a workgroup per segment): its kept points minus `offset`, in slot order
// from output slot `out_pos`, with its mask id, in rounds of the workgroup's size x PER with a
// shared-memory scan. Returns the next free output slot. The includer declares segs, pts, keep,
// outp, out_inst and PER.
#ifndef POMONA_CENTRE_PACK_GLSL
#define POMONA_CENTRE_PACK_GLSL

#include "workgroup_scan.glsl"

uint pack_segment(uint s, uint out_pos, vec3 offset) {
  const uint lid = gl_LocalInvocationID.x;
  const uint start = segs[s].a.x, cap = segs[s].a.y;
  const int id = int(segs[s].b.y);
  const uint round_size = gl_WorkGroupSize.x * PER;
  const uint rounds = (cap + round_size - 1u) / round_size;
  for (uint r = 0u; r < rounds; ++r) {
    const uint first = r * round_size + lid * PER;
    uint mine = 0u;
    [[unroll]] for (uint k = 0; k < PER; ++k)
      if (first + k < cap && keep[start + first + k] != 0u) ++mine;
    uint round_total;
    uint pos = out_pos + workgroup_scan(mine, round_total);
    [[unroll]] for (uint k = 0; k < PER; ++k) {
      const uint e = first + k;
      if (e < cap && keep[start + e] != 0u) {
        precise vec3 c = pts[start + e].xyz - offset;
        outp[pos] = vec4(c, 1.0);
        out_inst[pos] = id;
        ++pos;
      }
    }
    out_pos += round_total;
  }
  return out_pos;
}

#endif
