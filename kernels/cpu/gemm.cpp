// Gemm on the native CPU backend: row blocks across the thread pool, each an Eigen GEMM
// (vectorised for the target set by POMONA_CPU_ARCH), bias and activation fused per block.
#include <Eigen/Core>

#include "kernels/gemm.h"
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
    using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Eigen::Map<const Mat> Wm(W, N, K);
    // ~64 rows a task keeps each block's output in L2 next to the whole weight matrix.
    pool.ParallelFor(M, 64, [&](uint64_t r0, uint64_t r1) {
      const auto rows = static_cast<Eigen::Index>(r1 - r0);
      Eigen::Map<const Mat> Xm(X + r0 * K, rows, K);
      Eigen::Map<Mat> Ym(Y + r0 * N, rows, N);
      Ym.noalias() = Xm * Wm.transpose();
      if (B) Ym.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(B, N);
      if (act != Activation::kNone)
        for (Eigen::Index i = 0; i < Ym.size(); ++i) Ym.data()[i] = Activate(act, Ym.data()[i]);
    });
  }, "gemm");
}

}  // namespace pomona
