// Gemm on the native CPU backend: row blocks across the thread pool, each one Sgemm (OpenBLAS,
// else Eigen), bias and activation fused per block.
#include "kernels/nn/gemm.h"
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
      Sgemm(true, rows, N, K, X + r0 * K, K, W, K, 0.f, Yb, N);
      if (B)
        for (int64_t r = 0; r < rows; ++r)
          for (uint32_t c = 0; c < N; ++c) Yb[r * N + c] += B[c];
      if (act != Activation::kNone) ActivateRow(act, Yb, rows * N);
    });
  }, "gemm");
}

}  // namespace pomona
