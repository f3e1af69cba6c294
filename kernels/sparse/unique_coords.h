// UniqueCoords: the tail Voxelize and Downsample share. Each of them proposes one key per input
// row into a scratch hash table (its insert pass) and marks the row that owns each distinct key
// (its flag pass); this keeps the owners' keys in input order (compaction) and builds the hash
// table of the result, so the level's coordinates come out unique, ordered and looked up fast.
#pragma once
#include "kernels/sparse/compact.h"
#include "kernels/sparse/coord_hash.h"

namespace pomona {

class UniqueCoords {
 public:
  static Result<UniqueCoords> Create(std::shared_ptr<Context> ctx, uint64_t capacity);
  // Scratch the insert and flag passes write: the table (HashCapacity(capacity) uint32), one
  // candidate key (ivec4) and one ownership flag per input row.
  Buffer& table() const { return *table_; }
  Buffer& keys() const { return *keys_; }
  Buffer& flags() const { return *flags_; }
  uint32_t table_mask() const { return static_cast<uint32_t>(table_->bytes() / 4 - 1); }
  Status RecordClear(Stream& s) const;
  // After the flag pass: owners' keys -> out_coords rows 0 .. counts[out_slot], then out_table.
  // The input row count is counts[in_slot], or n when in_slot is kEmpty.
  Status RecordCompact(Stream& s, Buffer& counts, uint32_t in_slot, uint32_t n, uint32_t out_slot, Buffer& out_coords,
                     Buffer& out_table, const Buffer& status) const;

 private:
  std::shared_ptr<Compact> compact_;
  std::shared_ptr<CoordHash> hash_;
  std::shared_ptr<Buffer> table_, keys_, flags_, ranks_, blocks_;
  uint64_t capacity_ = 0;
};

}  // namespace pomona
