// CoordHash: an open-addressing hash table of sparse voxel coordinates in a storage buffer.
// A coordinate is (batch, x, y, z) as four int32 (ivec4 in the shaders); a table is a
// power-of-two array of uint32 holding indices into a coordinate array (kEmpty where free),
// probed linearly for at most `max_probes` slots. Running out of probes sets bit 0 of the
// status word, which the caller checks after the stream ran (CheckStatus).
// Counts of data-dependent lengths live on the device (a uint32 array, one slot per tensor),
// so a whole encoder records into one stream without reading anything back.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/dispatch.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

constexpr uint32_t kEmpty = 0xFFFFFFFFu;

struct Coord {
  int32_t b = 0, x = 0, y = 0, z = 0;
  bool operator==(const Coord& o) const { return b == o.b && x == o.x && y == o.y && z == o.z; }
  bool operator<(const Coord& o) const {
    if (b != o.b) return b < o.b;
    if (x != o.x) return x < o.x;
    if (y != o.y) return y < o.y;
    return z < o.z;
  }
};
static_assert(sizeof(Coord) == 16);

// The shaders' hash (shaders/include/sparse.glsl), for host-side tables and tests; inline, as
// the native kernel maps call it 27 times per voxel.
inline uint32_t HashCoord(const Coord& c) {
  auto rotl = [](uint32_t v) { return (v << 13) | (v >> 19); };
  uint32_t h = static_cast<uint32_t>(c.b) * 0x9E3779B1u;
  h ^= static_cast<uint32_t>(c.x) * 0x85EBCA77u;
  h = rotl(h);
  h ^= static_cast<uint32_t>(c.y) * 0xC2B2AE3Du;
  h = rotl(h);
  h ^= static_cast<uint32_t>(c.z) * 0x27D4EB2Fu;
  h ^= h >> 16;
  h *= 0x85EBCA6Bu;
  h ^= h >> 13;
  h *= 0xC2B2AE35u;
  h ^= h >> 16;
  return h;
}
struct CoordHasher {
  size_t operator()(const Coord& c) const { return HashCoord(c); }
};
// One level of a sparse tensor on the device, as the sparse ops take and fill it: the
// coordinates (rows of Coord, `capacity` of them), their hash table (HashCapacity(capacity)
// slots; null where no op of the level needs one), the row count in slot `slot` of `counts`
// (known to the device only: ops size their dispatches by it), and the tensor stride.
// Buffers are borrowed; a level on the input side is read, one on the output side written.
struct SparseLevel {
  Buffer* coords = nullptr;
  Buffer* table = nullptr;
  Buffer* counts = nullptr;
  uint32_t slot = 0;
  uint64_t capacity = 0;
  int32_t stride = 1;
};

// A level an op can use: coordinates and counts present, and a table where `table` is asked.
Status CheckLevel(const SparseLevel& l, bool table, const char* op, const char* which);
// An op's input and output levels: each usable, their counts in one buffer (the op's dispatches
// read the input's count and write the output's).
Status CheckLevels(const SparseLevel& in, bool in_table, const SparseLevel& out, bool out_table, const char* op);

// Table slots for `n` keys: a power of two >= 2n (load <= 0.5), at least 64.
uint64_t HashCapacity(uint64_t n);
// Kernel offset k (dx fastest) in units of the stride: odd K centred, even K one-sided.
std::array<int32_t, 3> KernelOffset(uint32_t k, uint32_t K);
// floor(c / s) * s per spatial axis for a power-of-two stride.
Coord Snap(const Coord& c, int32_t s);
class CoordHash {
 public:
  static constexpr uint32_t kMaxProbes = 128;
  static Result<CoordHash> Create(std::shared_ptr<Context> ctx);

  // Clears `table` (capacity = table.bytes()/4, a power of two) and inserts
  // coords[0 .. counts[slot]); among equal coordinates the smallest index is kept.
  Status RecordInsert(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, Buffer& table,
                    const Buffer& status, uint64_t max_rows) const;
  // out[q] = index in coords[0 .. counts[slot]) of queries[q], or kEmpty.
  Status RecordLookup(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, const Buffer& table,
                    const Buffer& queries, uint64_t nq, Buffer& out, const Buffer& status) const;
  // Status buffer (4 words, zeroed) and its check after the run.
  static Result<std::unique_ptr<Buffer>> CreateStatus(std::shared_ptr<Context> ctx);
  static Status CheckStatus(const Buffer& status);
  // The same on the status words read back in a stream (Stream::Download of its 16 bytes).
  static Status CheckStatusWords(const uint32_t* words);

  // CPU reference: index of the first occurrence of each query in coords, or kEmpty.
  static std::vector<uint32_t> ReferenceLookup(const std::vector<Coord>& coords, const std::vector<Coord>& queries);

 private:
  void RecordInsertNative(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, Buffer& table,
                          const Buffer& status, uint64_t max_rows) const;
  void RecordLookupNative(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, const Buffer& table,
                          const Buffer& queries, uint64_t nq, Buffer& out) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> insert_, lookup_;
  uint32_t wg_ = 64, per_ = 4;
};

}  // namespace pomona
