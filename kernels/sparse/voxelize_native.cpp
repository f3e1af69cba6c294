// Voxelize on the native CPU backend: floor((hi + lo) / voxel) in double (the PyTorch float64
// reference, exactly), unique voxels in first-occurrence order and their table in one pass.
#include <cmath>

#include "kernels/cpu/sparse_host.h"
#include "kernels/sparse/voxelize.h"

namespace pomona {

void Voxelize::RecordNative(Stream& s, const Buffer& points, const Buffer* lo, uint32_t n, Buffer& counts,
                            uint32_t out_slot, Buffer& out_coords, Buffer& out_table, const Buffer& status) const {
  const float* P = HostPtr<const float>(points);
  const float* L = lo ? HostPtr<const float>(*lo) : nullptr;
  uint32_t* C = HostPtr<uint32_t>(counts);
  Coord* out = HostPtr<Coord>(out_coords);
  uint32_t* table = HostPtr<uint32_t>(out_table);
  uint32_t* st = HostPtr<uint32_t>(status);
  const uint64_t slots = out_table.bytes() / 4;
  const double v = voxel_;
  s.Host([=] {
    auto key = [&](uint32_t i) {
      auto fl = [&](int a) {
        const double p = double(P[i * 4 + a]) + (L ? double(L[i * 4 + a]) : 0.0);
        return static_cast<int32_t>(std::floor(p / v));
      };
      return Coord{static_cast<int32_t>(P[i * 4 + 3]), fl(0), fl(1), fl(2)};
    };
    C[out_slot] = cpu::UniqueInto(n, key, out, table, slots, st);
  }, "voxelize");
}

}  // namespace pomona
