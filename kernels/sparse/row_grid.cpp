#include "kernels/sparse/row_grid.h"

#include <algorithm>

namespace pomona {

namespace {
struct RowGridPush {
  uint32_t slot0, entries, entry0, max_rows, mul, div, tiles, per_group;
  static constexpr const char* kFields = "slot0 entries entry0 max_rows mul div tiles per_group";
};
}  // namespace

Result<RowGrid> RowGrid::Create(std::shared_ptr<Context> ctx, uint32_t entries) {
  RowGrid g;
  g.entries_ = std::max(entries, 1u);
  POMONA_ASSIGN(g.kernel_, Kernel::Create(ctx, KernelSpec::For<RowGridPush>("row_grid", 2, {32})));
  POMONA_ASSIGN(g.args_, Buffer::Create(ctx, uint64_t{g.entries_} * 12));
  return g;
}

Status RowGrid::Record(Stream& s, const Buffer& counts, uint32_t slot0, uint64_t max_rows, RowShape shape,
                       uint32_t entry0, uint32_t n) const {
  if (uint64_t{entry0} + n > entries_)
    return Fail("row_grid: entries " + std::to_string(entry0) + ".." + std::to_string(entry0 + n) + " of " +
                std::to_string(entries_));
  // rows * mul stays in 32 bits: the bound is clamped where it would not (no level comes near).
  const uint64_t cap = std::min<uint64_t>(max_rows, (UINT32_MAX - shape.div) / std::max(shape.mul, 1u));
  s.Dispatch(*kernel_, {counts, *args_},
             RowGridPush{slot0, n, entry0, uint32_t(cap), std::max(shape.mul, 1u), std::max(shape.div, 1u),
                         std::max(shape.tiles, 1u), std::max(shape.per_group, 1u)},
             GridFor(n, 32), "row_grid");
  return {};
}

}  // namespace pomona
