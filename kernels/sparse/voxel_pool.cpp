#include "kernels/sparse/voxel_pool.h"

namespace pomona {

namespace {
struct PoolPush {
  uint32_t slot, F;
  static constexpr const char* kFields = "slot F";
};
}  // namespace

Result<VoxelPool> VoxelPool::Create(std::shared_ptr<Context> ctx, uint32_t channels) {
  VoxelPool p;
  p.ctx_ = ctx;
  p.channels_ = channels;
  POMONA_ASSIGN(p.kernel_, Kernel::Create(ctx, KernelSpec::For<PoolPush>("voxel_pool", 5, {p.wg_, channels})));
  return p;
}

Status VoxelPool::Record(Stream& s, const Buffer& x, const SparseLevel& level, uint32_t F, const Buffer& rows,
                         Buffer& out) const {
  POMONA_TRY(CheckLevel(level, false, "voxel_pool", "input"));
  const Buffer &coords = *level.coords, &counts = *level.counts;
  const uint32_t slot = level.slot;
  if (s.native()) { RecordNative(s, x, coords, counts, slot, F, rows, out); return {}; }
  s.Dispatch(*kernel_, {x, coords, rows, out, counts}, PoolPush{slot, F}, GridFor(uint64_t{F} * channels_, wg_), "voxel_pool");
  return {};
}

void VoxelPool::Reference(const std::vector<float>& x, const std::vector<Coord>& coords, uint32_t C, uint32_t F,
                          const std::vector<uint32_t>& rows, std::vector<float>& out) {
  std::vector<double> sum(uint64_t{F} * C, 0.0);
  std::vector<uint32_t> n(F, 0);
  for (size_t i = 0; i < coords.size(); ++i) {
    const int32_t f = coords[i].b;
    if (f < 0 || uint32_t(f) >= F) continue;
    ++n[f];
    for (uint32_t c = 0; c < C; ++c) sum[uint64_t(f) * C + c] += x[i * C + c];
  }
  for (uint32_t f = 0; f < F; ++f)
    for (uint32_t c = 0; c < C; ++c)
      out[uint64_t{rows[f]} * C + c] = n[f] ? static_cast<float>(sum[uint64_t{f} * C + c] / n[f]) : 0.f;
}

}  // namespace pomona
