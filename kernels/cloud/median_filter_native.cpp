// MedianFilter, native: the shader's exact median (on order bits) and distance test; segments across the pool.
#include <algorithm>
#include <bit>
#include <vector>

#include "kernels/cloud/median_filter.h"
#include "runtime/thread_pool.h"

namespace pomona {
namespace {

uint32_t Order(float f) {  // cloud.glsl float_order: -0 sorts below +0, as the shader's radix selection
  const uint32_t b = std::bit_cast<uint32_t>(f);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}
float Unorder(uint32_t u) { return std::bit_cast<float>((u & 0x80000000u) ? (u & 0x7fffffffu) : ~u); }

}  // namespace

Status MedianFilter::RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts,
                                  const Buffer& keep_in, Buffer& keep_out, Buffer& kept, Buffer& medians) const {
  const CloudSegmentGpu* segs = HostPtr<const CloudSegmentGpu>(*L.segs);
  const float* P = HostPtr<const float>(pts);
  const uint32_t* C = HostPtr<const uint32_t>(counts);
  const uint32_t* KI = HostPtr<const uint32_t>(keep_in);
  uint32_t* KO = HostPtr<uint32_t>(keep_out);
  uint32_t* K = HostPtr<uint32_t>(kept);
  float* M = HostPtr<float>(medians);
  const uint32_t nsegs = L.nsegs;
  const float r2 = r2_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(nsegs, 1, [&](uint64_t s0, uint64_t s1) {
      std::vector<uint32_t> v;
      for (uint64_t j = s0; j < s1; ++j) {
        const uint32_t start = segs[j].start, cap = segs[j].capacity, cnt = std::min(C[j], cap);
        const float* p = P + 4 * uint64_t(start);
        const uint32_t* ki = KI + start;
        uint32_t m = 0;
        for (uint32_t e = 0; e < cnt; ++e) m += ki[e] != 0u;
        float med[3] = {0.f, 0.f, 0.f};
        for (int a = 0; a < 3 && m; ++a) {
          v.clear();
          for (uint32_t e = 0; e < cnt; ++e)
            if (ki[e]) v.push_back(Order(p[4 * e + a]));
          const uint32_t k = (m - 1) / 2;
          std::nth_element(v.begin(), v.begin() + k, v.end());
          float val = Unorder(v[k]);
          if ((m & 1u) == 0u) {  // numpy's mean of the two middle values: the next order statistic
            const float sum = val + Unorder(*std::min_element(v.begin() + k + 1, v.end()));
            val = sum * 0.5f;
          }
          med[a] = val;
        }
        uint32_t kc = 0;
        for (uint32_t e = 0; e < cap; ++e) {
          uint32_t kv = 0;
          if (e < cnt && ki[e]) {
            const float dx = p[4 * e] - med[0], dy = p[4 * e + 1] - med[1], dz = p[4 * e + 2] - med[2];
            float d2 = dx * dx;
            d2 = d2 + dy * dy;
            d2 = d2 + dz * dz;
            kv = d2 <= r2 ? 1u : 0u;
          }
          KO[start + e] = kv;
          kc += kv;
        }
        K[j] = kc;
        M[4 * j] = med[0], M[4 * j + 1] = med[1], M[4 * j + 2] = med[2], M[4 * j + 3] = float(m);
      }
    });
  }, "median_filter");
  return {};
}

}  // namespace pomona
