// The body of kernel_map.comp (coordinates and hash table read through texel buffers) and
// kernel_map_storage.comp (STORAGE_READS: storage buffers, for devices with small texel buffers).
// Kernel (neighbour) map: nbr[o*KV + k] = index of out_coords[o] + offset_k * stride in the
// input level (its coordinates and hash table), or EMPTY; o < counts[out_slot], KV = K^3.
// p.mode 0: every (o, k). A submanifold map (the level's own coordinates, odd K) is symmetric,
// o's neighbour at d is j exactly when j's at -d is o, so it runs as two passes over nbr filled
// with EMPTY: mode 1 the centre (a row's own index, or the first row with its coordinates),
// mode 2 the offsets below the centre, each found j also getting o at the mirrored offset;
// a repeated coordinate's later rows (centre != o) search their upper offsets themselves.
// 14 searches a row instead of 27 (KernelMap::Record).
#include "common.glsl"
#include "sparse.glsl"

layout(constant_id = 1) const uint PER = 4;
layout(constant_id = 2) const uint K = 3;
layout(constant_id = 3) const uint MAX_PROBES = 128;
const uint KV = K * K * K, CENTRE = KV / 2u;

#ifdef STORAGE_READS
layout(std430, binding = 0) readonly buffer OutC { ivec4 out_c[]; };
layout(std430, binding = 1) readonly buffer InC { ivec4 in_c[]; };
layout(std430, binding = 2) readonly buffer Table { uint table[]; };
ivec4 out_coord(uint i) { return out_c[i]; }
ivec4 in_coord(uint i) { return in_c[i]; }
uint table_at(uint i) { return table[i]; }
#else
// Texel buffers: llvmpipe fetches a texel per lane, where it loads a storage buffer's ivec4 a
// component per lane (a loop with a branch each).
layout(binding = 0) uniform isamplerBuffer out_c;  // RGBA32I
layout(binding = 1) uniform isamplerBuffer in_c;   // RGBA32I
layout(binding = 2) uniform usamplerBuffer table;  // R32UI
ivec4 out_coord(uint i) { return texelFetch(out_c, int(i)); }
ivec4 in_coord(uint i) { return texelFetch(in_c, int(i)); }
uint table_at(uint i) { return texelFetch(table, int(i)).x; }
#endif
layout(std430, binding = 3) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 4) buffer Nbr { uint nbr[]; };
layout(push_constant) uniform P { uint out_slot, in_slot, mask; int stride; uint mode; } p;

uint find(ivec4 key, uint nin) {
  uint s = coord_hash(key) & p.mask;
  for (uint probe = 0; probe < MAX_PROBES; ++probe) {
    const uint cur = table_at(s);
    if (cur == EMPTY) break;
    if (cur < nin && in_coord(cur) == key) return cur;
    s = (s + 1u) & p.mask;
  }
  return EMPTY;
}

ivec4 at(uint o, uint k) { return out_coord(o) + ivec4(0, kernel_offset(k, K) * p.stride); }

void main() {
  const uint rows = counts[p.out_slot], nin = counts[p.in_slot];
  const uint per_row = p.mode == 0u ? KV : p.mode == 1u ? 1u : CENTRE;
  const uint n = rows * per_row;
  [[unroll]] for (uint e = 0; e < PER; ++e) {
    const uint i = sp_index(e, PER);
    if (i >= n) continue;
    const uint o = i / per_row, k = p.mode == 0u ? i % KV : p.mode == 1u ? CENTRE : i % CENTRE;
    const uint j = find(at(o, k), nin);
    nbr[o * KV + k] = j;
    if (p.mode != 2u) continue;
    if (nbr[o * KV + CENTRE] == o) {
      if (j != EMPTY && j * KV + KV <= uint(nbr.length())) nbr[j * KV + (KV - 1u - k)] = o;
    } else {
      nbr[o * KV + (KV - 1u - k)] = find(at(o, KV - 1u - k), nin);
    }
  }
}
