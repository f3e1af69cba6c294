// VoxelPool on the native CPU backend: voxels are sorted by batch, so each fruitlet is one run.
#include "kernels/sparse/coord_hash.h"
#include "kernels/sparse/voxel_pool.h"

namespace pomona {

void VoxelPool::RecordNative(Stream& s, const Buffer& x, const Buffer& coords, const Buffer& counts, uint32_t slot,
                             uint32_t F, const Buffer& rows, Buffer& out) const {
  const float* X = HostPtr<const float>(x);
  const Coord* c = HostPtr<const Coord>(coords);
  const uint32_t* Cn = HostPtr<const uint32_t>(counts);
  const uint32_t* R = HostPtr<const uint32_t>(rows);
  float* O = HostPtr<float>(out);
  const uint32_t C = channels_;
  s.Host([=] {
    const uint32_t n = Cn[slot];
    std::vector<double> sum(uint64_t{F} * C, 0.0);
    std::vector<uint32_t> cnt(F, 0);
    for (uint32_t i = 0; i < n; ++i) {
      const int32_t f = c[i].b;
      if (f < 0 || uint32_t(f) >= F) continue;
      ++cnt[f];
      for (uint32_t k = 0; k < C; ++k) sum[uint64_t(f) * C + k] += X[uint64_t{i} * C + k];
    }
    for (uint32_t f = 0; f < F; ++f)
      for (uint32_t k = 0; k < C; ++k)
        O[uint64_t{R[f]} * C + k] = cnt[f] ? static_cast<float>(sum[uint64_t{f} * C + k] / cnt[f]) : 0.f;
  }, "voxel_pool");
}

}  // namespace pomona
