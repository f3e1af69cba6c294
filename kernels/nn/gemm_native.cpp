// Gemm on the native CPU backend: row blocks across the thread pool, each through the register
// tiles W was packed for (PackTiles: bf16, or fp32 on AVX-512) or else one Sgemm (OpenBLAS,
// else Eigen); bias and activation fused per block.
#include "kernels/nn/gemm.h"

#include <cstring>

#include "kernels/cpu/activation_simd.h"
#include "kernels/cpu/bf16_gemm.h"
#include "kernels/cpu/fp32_gemm.h"
#include "kernels/cpu/sgemm.h"
#include "runtime/thread_pool.h"

namespace pomona {

void Gemm::PackTiles(const std::vector<float>& W) {
  if (!ctx_->native() || W.size() != uint64_t{n_} * k_) return;
  if (!want_bf16_ && !Fp32TilesWanted()) return;
  const std::vector<float> t = Transposed(W);  // [K, N], as the tiles' B
  if (want_bf16_)
    w_bf16_ = std::make_shared<const Bf16Weights>(Bf16Weights::Pack(t.data(), k_, n_));
  else
    w_fp32_ = std::make_shared<const Fp32Weights>(Fp32Weights::Pack(t.data(), k_, n_));
}

Status Gemm::RecordAdd(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M) const {
  if (!s.native()) return Fail("gemm: adding into the output is the native backend's (record an Add elsewhere)");
  if (act_ != Activation::kNone) return Fail("gemm: adding into the output takes no activation");
  if (M) RecordNative(s, x, w, bias, y, M, true);
  return {};
}

void Gemm::RecordNative(Stream& s, BufferView x, BufferView w, const BufferView* bias, BufferView y, uint64_t M,
                        bool add) const {
  const float* X = HostPtr<const float>(x);
  const float* W = HostPtr<const float>(w);
  const float* B = bias ? HostPtr<const float>(*bias) : nullptr;
  float* Y = HostPtr<float>(y);
  const uint32_t N = n_, K = k_;
  const Activation act = act_;
  const std::shared_ptr<const Bf16Weights> w16 = w_bf16_;
  const std::shared_ptr<const Fp32Weights> w32 = w_fp32_;
  const Bf16Isa isa = BestBf16Isa();
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    // The pool hands out ranges of at least 64 rows (a few per thread); the tiles take them 64
    // rows at a time, so that a block's output stays in L1/L2 from the bias through the
    // products to the activation (a whole range's bias pass, megabytes at a season's batch,
    // had evicted it before the products came back to it: 2.6x the time at 65536 rows).
    // OpenBLAS blocks a range itself.
    pool.ParallelFor(M, 64, [&](uint64_t t0, uint64_t t1) {
      const uint64_t step = (w16 || w32) ? 64 : t1 - t0;
      for (uint64_t r0 = t0, r1; r0 < t1; r0 = r1) {
        r1 = std::min(t1, r0 + step);
        const int64_t rows = int64_t(r1 - r0);
        float* Yb = Y + r0 * N;
        // The bias written first (added, with `add`) and the products added onto it (beta 1):
        // one pass over the block's output fewer than adding it after.
        if (B && add)
          for (int64_t r = 0; r < rows; ++r)
            for (uint32_t c = 0; c < N; ++c) Yb[r * N + c] += B[c];
        else if (B)
          for (int64_t r = 0; r < rows; ++r) std::memcpy(Yb + r * N, B, N * sizeof(float));
        if (w16 || w32) {
          if (!B && !add) std::memset(Yb, 0, size_t(rows) * N * sizeof(float));
          thread_local std::vector<const float*> src;
          thread_local std::vector<uint32_t> dst;
          src.resize(size_t(rows));
          dst.resize(size_t(rows));
          for (int64_t r = 0; r < rows; ++r) {
            src[size_t(r)] = X + (r0 + uint64_t(r)) * K;
            dst[size_t(r)] = uint32_t(r);
          }
          if (w16) GemmBf16ScatterAdd(isa, src.data(), dst.data(), uint32_t(rows), *w16, Yb, N);
          else GemmFp32ScatterAdd(src.data(), dst.data(), uint32_t(rows), *w32, Yb, N);
        } else {
          Sgemm(true, rows, N, K, X + r0 * K, K, W, K, B || add ? 1.f : 0.f, Yb, N);
        }
        ActivateRow(act, Yb, rows * N);
      }
    });
  }, "gemm");
}

}  // namespace pomona
