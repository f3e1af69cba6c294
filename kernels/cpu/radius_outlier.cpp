// RadiusOutlier, native: each segment's live points through the Reference (PCL rule); segments across the pool.
#include <algorithm>

#include "kernels/radius_outlier.h"
#include "runtime/thread_pool.h"

namespace pomona {

Status RadiusOutlier::RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts,
                                   Buffer& keep) const {
  const CloudSegmentGpu* segs = HostPtr<const CloudSegmentGpu>(*L.segs);
  const float* P = HostPtr<const float>(pts);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  uint32_t* K = HostPtr<uint32_t>(keep);
  const uint32_t nsegs = L.nsegs;
  const double radius = radius_;
  const int min_n = min_neighbours_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(nsegs, 1, [&](uint64_t s0, uint64_t s1) {
      for (uint64_t j = s0; j < s1; ++j) {
        const CloudSegmentGpu& sg = segs[j];
        const uint32_t cnt = std::min(C[j], sg.capacity);
        const auto ref = Reference(P + 4 * uint64_t(sg.start), cnt, radius, min_n);
        for (uint32_t e = 0; e < sg.capacity; ++e) K[sg.start + e] = e < cnt ? ref[e] : 0u;
      }
    });
  }, "radius_outlier");
  return {};
}

}  // namespace pomona
