// Host side of the sparse kernels' shared layout (shaders/include/sparse.glsl): the same hash
// tables (power-of-two uint32 arrays of row indices, linear probing from HashCoord) and counts
// slots, so native ops and Vulkan ops read and write the same data.
#pragma once
#include <cstdint>
#include <unordered_map>

#include "kernels/sparse/coord_hash.h"

namespace pomona::cpu {

// Index of `key` in coords through `table` (rows >= n are ignored), or kEmpty.
inline uint32_t Lookup(const uint32_t* table, uint32_t mask, const Coord* coords, uint32_t n, const Coord& key) {
  uint32_t s = HashCoord(key) & mask;
  for (uint32_t probe = 0; probe < CoordHash::kMaxProbes; ++probe) {
    const uint32_t cur = table[s];
    if (cur == kEmpty) return kEmpty;
    if (cur < n && coords[cur] == key) return cur;
    s = (s + 1) & mask;
  }
  return kEmpty;
}

// Finds `key` through `table` (rows of `keys`) or puts `index` in the first free slot; returns
// the row found or placed, or kEmpty when probing runs out. The shaders' insert, one thread.
inline uint32_t InsertOrFind(uint32_t* table, uint32_t mask, const Coord* keys, const Coord& key, uint32_t index) {
  uint32_t s = HashCoord(key) & mask;
  for (uint32_t probe = 0; probe < CoordHash::kMaxProbes; ++probe, s = (s + 1) & mask) {
    if (table[s] == kEmpty) return table[s] = index;
    if (keys[table[s]] == key) return table[s];
  }
  return kEmpty;
}

// Appends the distinct keys of key(0..n-1) to out in first-occurrence order and builds their
// table (cleared first); returns the count. Sets bit 0 of *status when probing runs out.
template <typename KeyOf>
uint32_t UniqueInto(uint32_t n, KeyOf key, Coord* out, uint32_t* table, uint64_t table_slots, uint32_t* status) {
  const uint32_t mask = static_cast<uint32_t>(table_slots - 1);
  std::fill(table, table + table_slots, kEmpty);
  uint32_t count = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const Coord k = key(i);
    const uint32_t r = InsertOrFind(table, mask, out, k, count);  // compares only placed rows
    if (r == count) out[count++] = k;
    else if (r == kEmpty) status[0] |= 1u;
  }
  return count;
}

}  // namespace pomona::cpu
