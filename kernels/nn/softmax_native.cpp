// Softmax on the native CPU backend: rows across the thread pool, max-shifted in float.
#include <cmath>

#include "kernels/nn/softmax.h"
#include "runtime/thread_pool.h"

namespace pomona {

void Softmax::RecordNative(Stream& s, BufferView x, BufferView y, uint64_t rows) const {
  const float* X = HostPtr<const float>(x);
  float* Y = HostPtr<float>(y);
  const uint32_t D = d_;
  const bool log = log_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(rows, 64, [&](uint64_t r0, uint64_t r1) {
      for (uint64_t r = r0; r < r1; ++r) {
        const float* xr = X + r * D;
        float* yr = Y + r * D;
        float mx = -INFINITY, sum = 0.f;
        for (uint32_t i = 0; i < D; ++i) mx = std::max(mx, xr[i]);
        for (uint32_t i = 0; i < D; ++i) sum += std::exp(xr[i] - mx);
        const float lse = std::log(sum), inv = 1.f / sum;
        for (uint32_t i = 0; i < D; ++i) yr[i] = log ? xr[i] - mx - lse : std::exp(xr[i] - mx) * inv;
      }
    });
  }, log ? "log_softmax" : "softmax");
}

}  // namespace pomona
