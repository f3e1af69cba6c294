// Centre, native: the shader's exact offset (lane sums, pairwise tree) and packing; images across the pool.
#include <algorithm>
#include <vector>

#include "kernels/cloud/centre.h"
#include "runtime/thread_pool.h"

namespace pomona {

Status Centre::RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& keep,
                            const Buffer& kept, Buffer& out_pts, Buffer& out_inst, Buffer& seg_out,
                            Buffer& image_out) const {
  const CloudImageGpu* images = HostPtr<const CloudImageGpu>(*L.images);
  const CloudSegmentGpu* segs = HostPtr<const CloudSegmentGpu>(*L.segs);
  const float* P = HostPtr<const float>(pts);
  const uint32_t* K = HostPtr<const uint32_t>(keep);
  const uint32_t* KC = HostPtr<const uint32_t>(kept);
  float* O = HostPtr<float>(out_pts);
  int32_t* OI = HostPtr<int32_t>(out_inst);
  uint32_t* SO = HostPtr<uint32_t>(seg_out);
  float* IO = HostPtr<float>(image_out);
  const uint32_t nimages = L.nimages, min_points = min_points_, lanes = wg_;
  constexpr uint32_t kMaxSegs = 4096;  // the shader's MAX_SEGS (Create's third constant)
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(nimages, 1, [&](uint64_t i0, uint64_t i1) {
      std::vector<float> red(3 * lanes);
      for (uint64_t img = i0; img < i1; ++img) {
        const uint32_t s0 = images[img].first_seg, ns = std::min(images[img].seg_count, kMaxSegs);
        // Invocation `lane` of the workgroup sums elements lane, lane + lanes, ... of every segment with a cloud.
        std::fill(red.begin(), red.end(), 0.f);
        uint32_t npts = 0;
        for (uint32_t j = 0; j < ns; ++j) {
          const CloudSegmentGpu& sg = segs[s0 + j];
          if (KC[s0 + j] < min_points) continue;
          npts += KC[s0 + j];
          for (uint32_t e = 0; e < sg.capacity; ++e)
            if (K[sg.start + e])
              for (int a = 0; a < 3; ++a) red[3 * (e % lanes) + a] += P[4 * uint64_t(sg.start + e) + a];
        }
        for (uint32_t off = lanes / 2; off > 0; off >>= 1)
          for (uint32_t l = 0; l < off; ++l)
            for (int a = 0; a < 3; ++a) red[3 * l + a] = red[3 * l + a] + red[3 * (l + off) + a];
        float offset[3] = {0.f, 0.f, 0.f};
        if (npts > 0)
          for (int a = 0; a < 3; ++a) offset[a] = red[a] / float(npts);
        uint32_t pos = images[img].slot_start;
        for (uint32_t j = 0; j < ns; ++j) {
          const uint32_t sj = s0 + j;
          const CloudSegmentGpu& sg = segs[sj];
          const bool has = KC[sj] >= min_points;
          SO[4 * sj] = pos, SO[4 * sj + 1] = has ? KC[sj] : 0u, SO[4 * sj + 2] = has ? 1u : 0u, SO[4 * sj + 3] = 0u;
          if (!has) continue;
          for (uint32_t e = 0; e < sg.capacity; ++e) {
            if (!K[sg.start + e]) continue;
            const float* q = P + 4 * uint64_t(sg.start + e);
            float* o = O + 4 * uint64_t(pos);
            o[0] = q[0] - offset[0], o[1] = q[1] - offset[1], o[2] = q[2] - offset[2], o[3] = 1.f;
            OI[pos++] = int32_t(sg.id);
          }
        }
        float* io = IO + 4 * img;
        io[0] = offset[0], io[1] = offset[1], io[2] = offset[2], io[3] = float(npts);
      }
    });
  }, "centre");
  return {};
}

}  // namespace pomona
