#include "kernels/sparse/kernel_map.h"

namespace pomona {

namespace {
struct MapPush {
  uint32_t out_slot, in_slot, mask;
  int32_t stride;
  uint32_t mode;  // 0 every offset; a submanifold map: 1 the centre, then 2 the lower half and mirrors
  static constexpr const char* kFields = "out_slot in_slot mask stride mode";
};
}  // namespace

Result<KernelMap> KernelMap::Create(std::shared_ptr<Context> ctx, uint32_t K) {
  KernelMap m;
  m.ctx_ = ctx;
  m.K_ = K;
  // Texel reads where the device's texel buffers cover a binding (the table's R32 texels are
  // the most), else kernel_map_storage.
  const bool texel = ctx->texel_reads(4);
  auto spec = KernelSpec::For<MapPush>(texel ? "kernel_map" : "kernel_map_storage", 5,
                                       {m.wg_, m.per_, K, CoordHash::kMaxProbes});
  if (texel)
    spec.WithTexel(0, VK_FORMAT_R32G32B32A32_SINT).WithTexel(1, VK_FORMAT_R32G32B32A32_SINT).WithTexel(2, VK_FORMAT_R32_UINT);
  POMONA_ASSIGN(m.kernel_, Kernel::Create(ctx, spec));
  // Vulkan passes sized by the level's row count (kernels/sparse/row_grid.h).
  if (!ctx->native()) {
    POMONA_ASSIGN(m.grid_, RowGrid::Create(ctx, 2));
  }
  return m;
}

Status KernelMap::Record(Stream& s, const SparseLevel& out, const SparseLevel& in, Buffer& nbr) const {
  POMONA_TRY(CheckLevels(in, true, out, false, "kernel_map"));
  const Buffer &out_coords = *out.coords, &counts = *out.counts, &in_coords = *in.coords, &in_table = *in.table;
  const uint32_t out_slot = out.slot, in_slot = in.slot;
  const uint64_t max_out = out.capacity;
  const int32_t in_stride = in.stride;
  if (s.native()) { RecordNative(s, out_coords, counts, out_slot, max_out, in_coords, in_slot, in_table, in_stride, nbr); return {}; }
  const uint32_t mask = static_cast<uint32_t>(in_table.bytes() / 4 - 1), kv = volume();
  auto pass = [&](uint32_t mode, uint32_t per_row, uint32_t entry) -> Status {
    POMONA_TRY(grid_.Record(s, counts, out_slot, max_out, {per_row, per_, 1, wg_}, entry));
    s.DispatchIndirect(*kernel_, {out_coords, in_coords, in_table, counts, nbr},
                       MapPush{out_slot, in_slot, mask, in_stride, mode}, grid_.args(), RowGrid::Offset(entry),
                       "kernel_map");
    return {};
  };
  // A submanifold map (the level's own coordinates, odd K) is symmetric: half the offsets are
  // searched, the others written from their mirror (kernel_map.comp), as on the native backend.
  if (&out_coords == &in_coords && out_slot == in_slot && K_ % 2 == 1) {
    s.Fill(nbr, kEmpty, max_out * kv * 4);
    POMONA_TRY(pass(1, 1, 0));
    return pass(2, kv / 2, 1);
  }
  return pass(0, kv, 0);
}

std::vector<uint32_t> KernelMap::Reference(const std::vector<Coord>& out_coords, const std::vector<Coord>& in_coords,
                                           uint32_t K, int32_t in_stride) {
  const uint32_t kv = K * K * K;
  std::vector<Coord> queries;
  queries.reserve(out_coords.size() * kv);
  for (const auto& o : out_coords)
    for (uint32_t k = 0; k < kv; ++k) {
      const auto d = KernelOffset(k, K);
      queries.push_back({o.b, o.x + d[0] * in_stride, o.y + d[1] * in_stride, o.z + d[2] * in_stride});
    }
  return CoordHash::ReferenceLookup(in_coords, queries);
}

}  // namespace pomona
