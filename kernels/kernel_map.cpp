#include "kernels/kernel_map.h"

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
  POMONA_ASSIGN(m.kernel_, Kernel::Create(ctx, KernelSpec::For<MapPush>("kernel_map", 5, {m.wg_, m.per_, K, CoordHash::kMaxProbes})));
  return m;
}

Status KernelMap::Record(Stream& s, const Buffer& out_coords, const Buffer& counts, uint32_t out_slot, uint64_t max_out,
                       const Buffer& in_coords, uint32_t in_slot, const Buffer& in_table, int32_t in_stride,
                       Buffer& nbr) const {
  if (s.native()) { RecordNative(s, out_coords, counts, out_slot, max_out, in_coords, in_slot, in_table, in_stride, nbr); return {}; }
  const uint32_t mask = static_cast<uint32_t>(in_table.bytes() / 4 - 1), kv = volume();
  auto pass = [&](uint32_t mode, uint64_t per_row) {
    s.Dispatch(*kernel_, {out_coords, in_coords, in_table, counts, nbr}, MapPush{out_slot, in_slot, mask, in_stride, mode},
               GridFor(max_out * per_row, wg_, per_), "kernel_map");
  };
  // A submanifold map (the level's own coordinates, odd K) is symmetric: half the offsets are
  // searched, the others written from their mirror (kernel_map.comp), as on the native backend.
  if (&out_coords == &in_coords && out_slot == in_slot && K_ % 2 == 1) {
    s.Fill(nbr, kEmpty, max_out * kv * 4);
    pass(1, 1);
    pass(2, kv / 2);
  } else {
    pass(0, kv);
  }
  return {};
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
