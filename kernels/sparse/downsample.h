// Downsample: the output coordinates of a strided convolution, unique(floor(c / s) * s) of a
// level's coordinates (s = the output tensor stride, a power of two), in first-occurrence order
// (sorted by batch when the input is), their count in counts[out_slot] and their hash table.
#pragma once
#include "kernels/sparse/unique_coords.h"

namespace pomona {

class Downsample {
 public:
  static Result<Downsample> Create(std::shared_ptr<Context> ctx, uint64_t max_in);
  // in: the level's rows 0 .. its count; out (the same counts buffer, its stride the output
  // tensor stride): coordinates of max_in rows and a table of HashCapacity(max_in) slots, filled.
  Status Record(Stream& s, const SparseLevel& in, const SparseLevel& out, const Buffer& status) const;
  static std::vector<Coord> Reference(const std::vector<Coord>& in, int32_t out_stride);

 private:
  void RecordNative(Stream& s, const Buffer& in_coords, Buffer& counts, uint32_t in_slot, int32_t out_stride, uint32_t out_slot, Buffer& out_coords, Buffer& out_table, const Buffer& status) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> insert_, flag_;
  std::shared_ptr<UniqueCoords> unique_;
  uint64_t max_in_ = 0;
  uint32_t wg_ = 64, per_ = 4;
};

}  // namespace pomona
