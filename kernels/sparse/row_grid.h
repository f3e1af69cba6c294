// RowGrid: sizes a dispatch by a row count only the device knows (a level's voxels, a pair
// list's length), so no workgroup runs past it. The host bounds those counts (ShapeEncoder's
// per-level caps are 1.5-2.8x the voxels at the coarse levels), and a CPU driver runs a
// returned invocation's code masked rather than skipping it: a grid sized for the bound costs
// nearly what the rows past the count would. Record writes the counts (shaders/sparse/row_grid.comp);
// Stream::DispatchIndirect reads them.
//
//   grid.Record(s, counts, slot, max_rows, {.tiles = 16, .div = 8, .per_group = 64}, 0);
//   s.DispatchIndirect(*kernel, {...}, push, grid.args(), RowGrid::Offset(0), "label");
#pragma once
#include "runtime/stream.h"

namespace pomona {

// threads = ceil(rows * mul / div) * tiles, in workgroups of per_group invocations.
struct RowShape {
  uint32_t mul = 1, div = 1, tiles = 1, per_group = 64;
};

class RowGrid {
 public:
  static Result<RowGrid> Create(std::shared_ptr<Context> ctx, uint32_t entries);
  // args[entry0 + i] for rows = min(counts[slot0 + i], max_rows), i < n (one entry by default).
  Status Record(Stream& s, const Buffer& counts, uint32_t slot0, uint64_t max_rows, RowShape shape, uint32_t entry0,
                uint32_t n = 1) const;
  const Buffer& args() const { return *args_; }
  static uint64_t Offset(uint32_t entry) { return uint64_t{entry} * 12; }

 private:
  std::shared_ptr<Kernel> kernel_;
  std::shared_ptr<Buffer> args_;
  uint32_t entries_ = 0;
};

}  // namespace pomona
