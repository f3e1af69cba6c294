// VoxelPool: mean of the voxel features per fruitlet (batch index), the shape descriptor.
// Voxels must be sorted by batch (every sparse op here keeps that order). out[rows[f]] for
// f < F; a fruitlet without voxels gets zeros. Rows let the descriptors land directly in the
// matcher's padded token layout.
#pragma once
#include "kernels/sparse/coord_hash.h"

namespace pomona {

class VoxelPool {
 public:
  static Result<VoxelPool> Create(std::shared_ptr<Context> ctx, uint32_t channels);
  // x: the features of `level`'s voxels (batch = fruitlet); out[rows[f]] for f < F.
  Status Record(Stream& s, const Buffer& x, const SparseLevel& level, uint32_t F, const Buffer& rows, Buffer& out) const;
  static void Reference(const std::vector<float>& x, const std::vector<Coord>& coords, uint32_t C, uint32_t F,
                        const std::vector<uint32_t>& rows, std::vector<float>& out);

 private:
  void RecordNative(Stream& s, const Buffer& x, const Buffer& coords, const Buffer& counts, uint32_t slot, uint32_t F, const Buffer& rows, Buffer& out) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t channels_ = 0, wg_ = 64;
};

}  // namespace pomona
