// Prune: the decoder's occupancy classifier Linear(C -> 1) on every voxel of a level and the
// pruning of voxels whose logit is < 0: logits[i] for i < counts[in_slot], then an
// order-preserving compaction of the kept voxels' coordinates and C features into the output
// level (count in counts[out_slot]; ranks[i] = new index or kEmpty).
// Test and bench only, as conv_transpose (the pretraining decoder trains in PyTorch, tools/train).
#pragma once
#include "kernels/sparse/compact.h"

namespace pomona {

class Prune {
 public:
  static Result<Prune> Create(std::shared_ptr<Context> ctx, uint32_t channels, uint64_t max_in);
  // w: C weights, c: the bias.
  Status SetWeights(const std::vector<float>& w, float c);
  // in: the level classified; out: the kept voxels' level (the same counts buffer), its
  // coordinates filled, their features in out_feat; logits: one per input voxel.
  Status Record(Stream& s, const Buffer& x, const SparseLevel& in, const SparseLevel& out, Buffer& logits,
                Buffer& out_feat) const;
  const Buffer& ranks() const { return *ranks_; }

  // Returns the kept count; fills logits (one per input), kept coordinates and features.
  static uint32_t Reference(const std::vector<float>& x, const std::vector<Coord>& coords, const std::vector<float>& w,
                            float c, std::vector<float>& logits, std::vector<Coord>& out_coords,
                            std::vector<float>& out_feat);

 private:
  void RecordClassifyNative(Stream& s, const Buffer& x, const Buffer& counts, uint32_t in_slot, Buffer& logits) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  std::shared_ptr<Compact> compact_;
  std::shared_ptr<Buffer> w_, flags_, ranks_, blocks_;
  uint32_t channels_ = 0, wg_ = 64, per_ = 4;
  uint64_t max_in_ = 0;
};

}  // namespace pomona
