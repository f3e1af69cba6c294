#include "kernels/kernel_map.h"

namespace pomona {

namespace {
struct MapPush {
  uint32_t out_slot, in_slot, mask;
  int32_t stride;
  static constexpr const char* kFields = "out_slot in_slot mask stride";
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
  const MapPush push{out_slot, in_slot, static_cast<uint32_t>(in_table.bytes() / 4 - 1), in_stride};
  s.Dispatch(*kernel_, {out_coords, in_coords, in_table, counts, nbr}, push, GridFor(max_out * volume(), wg_, per_),
             "kernel_map");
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
