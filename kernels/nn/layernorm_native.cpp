// LayerNorm on the native CPU backend: rows across the thread pool, two passes per row, each
// reduction in vector partial sums (kernels/cpu/reduce_simd.h).
#include <cmath>

#include "kernels/cpu/reduce_simd.h"
#include "kernels/nn/layernorm.h"
#include "runtime/thread_pool.h"

namespace pomona {

void LayerNorm::RecordNative(Stream& s, BufferView x, BufferView gamma, BufferView beta, BufferView y, uint64_t rows) const {
  const float* X = HostPtr<const float>(x);
  const float* G = HostPtr<const float>(gamma);
  const float* Bt = HostPtr<const float>(beta);
  float* Y = HostPtr<float>(y);
  const uint32_t D = d_;
  const float eps = eps_, rd = inv_d();
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(rows, 64, [&](uint64_t r0, uint64_t r1) {
      for (uint64_t r = r0; r < r1; ++r) {
        const float* xr = X + r * D;
        const float mean = cpu::Sum(xr, D) * rd;
        const float inv = 1.f / std::sqrt(cpu::SumSquaresAbout(xr, mean, D) * rd + eps);
        float* yr = Y + r * D;
        for (uint32_t i = 0; i < D; ++i) yr[i] = (xr[i] - mean) * inv * G[i] + Bt[i];
      }
    });
  }, "layernorm");
}

}  // namespace pomona
