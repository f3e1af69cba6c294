// Compact on the native CPU backend: one ordered pass (the ranks are a running count).
#include <cstring>

#include "kernels/sparse/compact.h"

namespace pomona {

void Compact::RecordNative(Stream& s, const CompactArgs& a) const {
  const uint32_t* flags = HostPtr<const uint32_t>(*a.flags);
  uint32_t* counts = HostPtr<uint32_t>(*a.counts);
  const Coord* src = HostPtr<const Coord>(*a.src_coords);
  Coord* dst = HostPtr<Coord>(*a.dst_coords);
  const uint32_t C = channels_;
  const float* sf = C && a.src_feat ? HostPtr<const float>(*a.src_feat) : nullptr;
  float* df = C && a.dst_feat ? HostPtr<float>(*a.dst_feat) : nullptr;
  uint32_t* ranks = HostPtr<uint32_t>(*a.ranks);
  const uint32_t in_slot = a.in_slot, host_n = a.n, out_slot = a.out_slot;
  const uint64_t capacity = a.capacity;
  s.Host([=] {
    const uint64_t n = std::min<uint64_t>(in_slot == kEmpty ? host_n : counts[in_slot], capacity);
    uint32_t r = 0;
    for (uint64_t i = 0; i < n; ++i) {
      if (!flags[i]) {
        ranks[i] = kEmpty;
        continue;
      }
      dst[r] = src[i];
      if (sf && df) std::memcpy(df + uint64_t{r} * C, sf + i * C, C * sizeof(float));
      ranks[i] = r++;
    }
    counts[out_slot] = r;
  }, "compact");
}

}  // namespace pomona
