// Attention on the native CPU backend: one task per (pair, image, head); T is at most a few
// dozen tokens, so scores, softmax and the weighted sum stay in registers and L1.
#include <cmath>
#include <vector>

#include "kernels/match/attention.h"
#include "runtime/thread_pool.h"

namespace pomona {

void Attention::RecordNative(Stream& s, BufferView qkv, BufferView counts, BufferView out, uint32_t pairs,
                             uint32_t tokens) const {
  const float* Q = HostPtr<const float>(qkv);
  const uint32_t* Cn = HostPtr<const uint32_t>(counts);
  float* O = HostPtr<float>(out);
  const uint32_t D = D_, H = H_, T = tokens, dh = D_ / H_;
  const bool cross = cross_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const float scale = 1.f / std::sqrt(float(dh));
    pool.ParallelFor(uint64_t{pairs} * 2 * H, 16, [&](uint64_t i0, uint64_t i1) {
      std::vector<float> sc(T);
      for (uint64_t i = i0; i < i1; ++i) {
        const uint32_t h = uint32_t(i % H), g = uint32_t(i / H % 2), p = uint32_t(i / (2 * H));
        const uint32_t kg = cross ? 1 - g : g, nk = Cn[p * 2 + kg];
        const float* kbase = Q + uint64_t(p * 2 + kg) * T * 3 * D;
        for (uint32_t t = 0; t < T; ++t) {
          const float* q = Q + (uint64_t(p * 2 + g) * T + t) * 3 * D + h * dh;
          float mx = -INFINITY;
          for (uint32_t j = 0; j < T; ++j) {
            const float* k = kbase + uint64_t{j} * 3 * D + D + h * dh;
            float acc = 0.f;
            for (uint32_t c = 0; c < dh; ++c) acc += q[c] * k[c];
            sc[j] = j < nk ? acc * scale : -1.0e9f;  // the model's masked_fill
            mx = std::max(mx, sc[j]);
          }
          float sum = 0.f;
          for (uint32_t j = 0; j < T; ++j) sum += (sc[j] = std::exp(sc[j] - mx));
          const float inv = 1.f / sum;
          float* o = O + (uint64_t(p * 2 + g) * T + t) * D + h * dh;
          for (uint32_t c = 0; c < dh; ++c) o[c] = 0.f;
          for (uint32_t j = 0; j < T; ++j) {
            const float wj = sc[j] * inv;
            const float* v = kbase + uint64_t{j} * 3 * D + 2 * D + h * dh;
            for (uint32_t c = 0; c < dh; ++c) o[c] += wj * v[c];
          }
        }
      }
    });
  }, "attention");
}

}  // namespace pomona
