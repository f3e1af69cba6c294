// Prune on the native CPU backend: the classifier in float as the shader (bias first, then the
// channels in order), rows across the thread pool; the compaction is Compact's native pass.
#include "kernels/sparse/prune.h"
#include "runtime/thread_pool.h"

namespace pomona {

void Prune::RecordClassifyNative(Stream& s, const Buffer& x, const Buffer& counts, uint32_t in_slot,
                                 Buffer& logits) const {
  const float* X = HostPtr<const float>(x);
  const float* W = HostPtr<const float>(*w_);
  const uint32_t* Cn = HostPtr<const uint32_t>(counts);
  float* L = HostPtr<float>(logits);
  uint32_t* F = HostPtr<uint32_t>(*flags_);
  const uint32_t C = channels_;
  const uint64_t max_in = max_in_;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint64_t n = std::min<uint64_t>(Cn[in_slot], max_in);
    pool.ParallelFor(n, 1024, [&](uint64_t i0, uint64_t i1) {
      for (uint64_t i = i0; i < i1; ++i) {
        float acc = W[C];
        for (uint32_t c = 0; c < C; ++c) acc += W[c] * X[i * C + c];
        L[i] = acc;
        F[i] = acc >= 0.f ? 1u : 0u;
      }
    });
  }, "prune_classify");
}

}  // namespace pomona
