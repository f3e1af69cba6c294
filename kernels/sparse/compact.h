// Compact: order-preserving stream compaction on the device. Elements i < n with flags[i] != 0
// move to dst at their rank (the exclusive prefix sum of the flags): a coordinate row and,
// when channels > 0, a row of `channels` floats; ranks[i] gets the new index (kEmpty when
// dropped) and counts[out_slot] the number kept. n is counts[in_slot], or a host count
// (in_slot = kEmpty). Three dispatches: block sums, one-workgroup scan, scatter.
#pragma once
#include <memory>
#include <vector>

#include "kernels/sparse/coord_hash.h"

namespace pomona {

struct CompactArgs {
  const Buffer* flags = nullptr;   // uint32 per element
  const Buffer* counts = nullptr;
  uint32_t in_slot = kEmpty, n = 0, out_slot = 0;
  uint64_t capacity = 0;           // upper bound of n (sizes the dispatch)
  const Buffer* src_coords = nullptr;
  Buffer* dst_coords = nullptr;
  const Buffer* src_feat = nullptr;  // channels floats per element (unused if channels == 0)
  Buffer* dst_feat = nullptr;
  Buffer* ranks = nullptr;           // uint32 per element
  Buffer* blocks = nullptr;          // BlockCount(capacity) uint32 of scratch
};

class Compact {
 public:
  static Result<Compact> Create(std::shared_ptr<Context> ctx, uint32_t channels);
  uint64_t BlockCount(uint64_t capacity) const;
  Status Record(Stream& s, const CompactArgs& a) const;
  uint32_t channels() const { return channels_; }

  // CPU reference: returns the kept count; fills dst rows and ranks.
  static uint32_t Reference(const std::vector<uint32_t>& flags, const std::vector<Coord>& src_coords,
                            const std::vector<float>& src_feat, uint32_t channels, std::vector<Coord>& dst_coords,
                            std::vector<float>& dst_feat, std::vector<uint32_t>& ranks);

 private:
  void RecordNative(Stream& s, const CompactArgs& a) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> sums_, scan_, scatter_;
  std::shared_ptr<Buffer> dummy_;
  uint32_t channels_ = 0, wg_ = 64, per_ = 16;
};

}  // namespace pomona
