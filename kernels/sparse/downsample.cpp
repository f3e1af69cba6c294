#include "kernels/sparse/downsample.h"

#include <unordered_set>

namespace pomona {

namespace {
struct DownPush {
  uint32_t slot, mask;
  int32_t stride;
  static constexpr const char* kFields = "slot mask stride";
};
}  // namespace

Result<Downsample> Downsample::Create(std::shared_ptr<Context> ctx, uint64_t max_in) {
  Downsample d;
  d.ctx_ = ctx;
  d.max_in_ = std::max<uint64_t>(max_in, 1);
  POMONA_ASSIGN(d.insert_, Kernel::Create(ctx, KernelSpec::For<DownPush>("downsample", 6, {d.wg_, d.per_, 0, CoordHash::kMaxProbes})));
  POMONA_ASSIGN(d.flag_, Kernel::Create(ctx, KernelSpec::For<DownPush>("downsample", 6, {d.wg_, d.per_, 1, CoordHash::kMaxProbes})));
  POMONA_ASSIGN(auto u, UniqueCoords::Create(ctx, d.max_in_));
  d.unique_ = std::make_shared<UniqueCoords>(std::move(u));
  return d;
}

Status Downsample::Record(Stream& s, const SparseLevel& in, const SparseLevel& out, const Buffer& status) const {
  POMONA_TRY(CheckLevels(in, false, out, true, "downsample"));
  const Buffer& in_coords = *in.coords;
  Buffer &counts = *in.counts, &out_coords = *out.coords, &out_table = *out.table;
  const uint32_t in_slot = in.slot, out_slot = out.slot;
  const int32_t out_stride = out.stride;
  if (s.native()) { RecordNative(s, in_coords, counts, in_slot, out_stride, out_slot, out_coords, out_table, status); return {}; }
  const UniqueCoords& u = *unique_;
  POMONA_TRY(u.RecordClear(s));
  const DownPush push{in_slot, u.table_mask(), out_stride};
  const Grid g = GridFor(max_in_, wg_, per_);
  s.Dispatch(*insert_, {in_coords, u.table(), counts, u.keys(), u.flags(), status}, push, g, "downsample_insert");
  s.Dispatch(*flag_, {in_coords, u.table(), counts, u.keys(), u.flags(), status}, push, g, "downsample_flag");
  POMONA_TRY(u.RecordCompact(s, counts, in_slot, 0, out_slot, out_coords, out_table, status));
  return {};
}

std::vector<Coord> Downsample::Reference(const std::vector<Coord>& in, int32_t out_stride) {
  std::vector<Coord> out;
  std::unordered_set<Coord, CoordHasher> seen;
  for (const auto& c : in) {
    const Coord k = Snap(c, out_stride);
    if (seen.insert(k).second) out.push_back(k);
  }
  return out;
}

}  // namespace pomona
