// KernelMap: the neighbour map of a sparse convolution. For each output coordinate o of a level
// and each kernel offset k (K^3 of them, dx fastest; odd K centred, even K one-sided, in units
// of the input tensor stride) nbr[o*K^3 + k] = the input voxel at o + offset_k, or kEmpty.
#pragma once
#include "kernels/sparse/coord_hash.h"
#include "kernels/sparse/row_grid.h"

namespace pomona {

class KernelMap {
 public:
  static Result<KernelMap> Create(std::shared_ptr<Context> ctx, uint32_t K);
  uint32_t volume() const { return K_ * K_ * K_; }
  // nbr: out.capacity * K^3 uint32. Offsets are in units of in.stride; the levels share one
  // counts buffer, and `in` needs its table. out == in (same coordinates and slot, odd K) is a
  // submanifold map.
  Status Record(Stream& s, const SparseLevel& out, const SparseLevel& in, Buffer& nbr) const;
  static std::vector<uint32_t> Reference(const std::vector<Coord>& out_coords, const std::vector<Coord>& in_coords,
                                         uint32_t K, int32_t in_stride);

 private:
  void RecordNative(Stream& s, const Buffer& out_coords, const Buffer& counts, uint32_t out_slot, uint64_t max_out, const Buffer& in_coords, uint32_t in_slot, const Buffer& in_table, int32_t in_stride, Buffer& nbr) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  RowGrid grid_;  // Vulkan: the passes' sizes
  uint32_t K_ = 3, wg_ = 64, per_ = 4;
};

}  // namespace pomona
