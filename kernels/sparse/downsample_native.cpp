// Downsample on the native CPU backend: unique snapped coordinates in first-occurrence order.
#include "kernels/cpu/sparse_host.h"
#include "kernels/sparse/downsample.h"

namespace pomona {

void Downsample::RecordNative(Stream& s, const Buffer& in_coords, Buffer& counts, uint32_t in_slot, int32_t out_stride,
                              uint32_t out_slot, Buffer& out_coords, Buffer& out_table, const Buffer& status) const {
  const Coord* in = HostPtr<const Coord>(in_coords);
  uint32_t* C = HostPtr<uint32_t>(counts);
  Coord* out = HostPtr<Coord>(out_coords);
  uint32_t* table = HostPtr<uint32_t>(out_table);
  uint32_t* st = HostPtr<uint32_t>(status);
  const uint64_t slots = out_table.bytes() / 4, max_in = max_in_;
  s.Host([=] {
    const uint32_t n = static_cast<uint32_t>(std::min<uint64_t>(C[in_slot], max_in));
    C[out_slot] = cpu::UniqueInto(n, [&](uint32_t i) { return Snap(in[i], out_stride); }, out, table, slots, st);
  }, "downsample");
}

}  // namespace pomona
