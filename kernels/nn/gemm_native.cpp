// Gemm on the native CPU backend: row blocks across the thread pool, each one Sgemm (OpenBLAS,
// else Eigen), bias and activation fused per block.
#include "kernels/nn/gemm.h"

#include <cstring>

#include "kernels/cpu/activation_simd.h"
#include "kernels/cpu/sgemm.h"
#include "runtime/thread_pool.h"

namespace pomona {

void Gemm::RecordNative(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M) const {
  const float* X = HostPtr<const float>(x);
  const float* W = HostPtr<const float>(w);
  const float* B = bias ? HostPtr<const float>(*bias) : nullptr;
  float* Y = HostPtr<float>(y);
  const uint32_t N = n_, K = k_;
  const Activation act = act_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    // ~64 rows a task keeps each block's output in L2 next to the whole weight matrix.
    pool.ParallelFor(M, 64, [&](uint64_t r0, uint64_t r1) {
      const int64_t rows = int64_t(r1 - r0);
      float* Yb = Y + r0 * N;
      // The bias written first and the products added onto it (beta 1): one pass over the
      // block's output fewer than adding it after.
      if (B)
        for (int64_t r = 0; r < rows; ++r) std::memcpy(Yb + r * N, B, N * sizeof(float));
      Sgemm(true, rows, N, K, X + r0 * K, K, W, K, B ? 1.f : 0.f, Yb, N);
      ActivateRow(act, Yb, rows * N);
    });
  }, "gemm");
}

}  // namespace pomona
