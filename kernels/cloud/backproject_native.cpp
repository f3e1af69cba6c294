// Backproject, native: each slot through the shader-exact Reference; bands of slots across the pool.
#include "kernels/cloud/backproject.h"
#include "runtime/thread_pool.h"

namespace pomona {

Status Backproject::RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pix, const Buffer& disp,
                                 Buffer& pts) const {
  const CloudImageGpu* images = HostPtr<const CloudImageGpu>(*L.images);
  const CloudSegmentGpu* segs = HostPtr<const CloudSegmentGpu>(*L.segs);
  const uint32_t* seg_of = HostPtr<const uint32_t>(*L.seg_of);
  const uint32_t* P = HostPtr<const uint32_t>(pix);
  const float* D = HostPtr<const float>(disp);
  float* out = HostPtr<float>(pts);
  const uint32_t n = L.slots;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(n, 4096, [&](uint64_t i0, uint64_t i1) {
      for (uint64_t i = i0; i < i1; ++i) {
        const CloudImageGpu& im = images[segs[seg_of[i]].image];
        const uint32_t px = P[i];
        // The disparity is read only for pixels of the packed rows, as the shader does.
        uint32_t at = 0;
        const float d = PackedIndex(im, px, &at) ? D[at] : 0.f;
        float xyz[3];
        float* o = out + 4 * i;
        if (Reference(im, d, px, xyz))
          o[0] = xyz[0], o[1] = xyz[1], o[2] = xyz[2], o[3] = 1.f;
        else
          o[0] = o[1] = o[2] = o[3] = 0.f;
      }
    });
  }, "backproject");
  return {};
}

}  // namespace pomona
