#include "kernels/sparse/voxelize.h"

#include <cmath>
#include <unordered_set>

namespace pomona {

namespace {
struct VoxPush {
  uint32_t n, mask;
  static constexpr const char* kFields = "n mask";
};
}  // namespace

Result<Voxelize> Voxelize::Create(std::shared_ptr<Context> ctx, uint64_t max_points, double voxel) {
  Voxelize v;
  v.ctx_ = ctx;
  v.max_points_ = std::max<uint64_t>(max_points, 1);
  v.voxel_ = voxel;
  const float vhi = static_cast<float>(voxel), vlo = static_cast<float>(voxel - double(vhi));
  const uint32_t bh = FloatBits(vhi), bl = FloatBits(vlo);
  POMONA_ASSIGN(v.insert_, Kernel::Create(ctx, KernelSpec::For<VoxPush>("voxelize", 6, {v.wg_, v.per_, 0, CoordHash::kMaxProbes, bh, bl})));
  POMONA_ASSIGN(v.flag_, Kernel::Create(ctx, KernelSpec::For<VoxPush>("voxelize", 6, {v.wg_, v.per_, 1, CoordHash::kMaxProbes, bh, bl})));
  POMONA_ASSIGN(v.zero_lo_, Buffer::Create(ctx, v.max_points_ * 16));
  POMONA_TRY(v.zero_lo_->Fill(0));
  POMONA_ASSIGN(auto u, UniqueCoords::Create(ctx, v.max_points_));
  v.unique_ = std::make_shared<UniqueCoords>(std::move(u));
  return v;
}

Status Voxelize::Record(Stream& s, const Buffer& points, const Buffer* lo, uint32_t n, const SparseLevel& out,
                        const Buffer& status) const {
  POMONA_TRY(CheckLevel(out, true, "voxelize", "output"));
  Buffer &counts = *out.counts, &out_coords = *out.coords, &out_table = *out.table;
  const uint32_t out_slot = out.slot;
  if (s.native()) { RecordNative(s, points, lo, n, counts, out_slot, out_coords, out_table, status); return {}; }
  const Buffer& l = lo ? *lo : *zero_lo_;
  const UniqueCoords& u = *unique_;
  POMONA_TRY(u.RecordClear(s));
  const VoxPush push{n, u.table_mask()};
  const Grid g = GridFor(n, wg_, per_);
  s.Dispatch(*insert_, {points, u.table(), u.keys(), u.flags(), status, l}, push, g, "voxelize_insert");
  s.Dispatch(*flag_, {points, u.table(), u.keys(), u.flags(), status, l}, push, g, "voxelize_flag");
  POMONA_TRY(u.RecordCompact(s, counts, kEmpty, n, out_slot, out_coords, out_table, status));
  return {};
}

void Voxelize::SplitPoints(const std::vector<std::array<double, 3>>& xyz, const std::vector<int32_t>& batch,
                           std::vector<float>& hi, std::vector<float>& lo) {
  hi.assign(xyz.size() * 4, 0.f);
  lo.assign(xyz.size() * 4, 0.f);
  for (size_t i = 0; i < xyz.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      hi[i * 4 + a] = static_cast<float>(xyz[i][a]);
      lo[i * 4 + a] = static_cast<float>(xyz[i][a] - double(hi[i * 4 + a]));
    }
    hi[i * 4 + 3] = static_cast<float>(batch[i]);
  }
}

std::vector<Coord> Voxelize::Reference(const std::vector<std::array<double, 4>>& points, double voxel) {
  std::vector<Coord> out;
  std::unordered_set<Coord, CoordHasher> seen;
  for (const auto& p : points) {
    Coord c{static_cast<int32_t>(p[3]), static_cast<int32_t>(std::floor(p[0] / voxel)),
            static_cast<int32_t>(std::floor(p[1] / voxel)), static_cast<int32_t>(std::floor(p[2] / voxel))};
    if (seen.insert(c).second) out.push_back(c);
  }
  return out;
}

}  // namespace pomona
