// DualSoftmax on the native CPU backend: the reference's per-pair computation, pairs across
// the thread pool (double-precision scores, as the reference).
#include "kernels/match/dual_softmax.h"
#include "runtime/thread_pool.h"

namespace pomona {

void DualSoftmax::RecordNative(Stream& s, BufferView f, BufferView counts, BufferView log_assign, BufferView matches,
                               BufferView scores, uint32_t pairs, float threshold, uint32_t tokens) const {
  const float* F = HostPtr<const float>(f);
  const uint32_t* Cn = HostPtr<const uint32_t>(counts);
  float* LA = HostPtr<float>(log_assign);
  int32_t* M = HostPtr<int32_t>(matches);
  float* S = HostPtr<float>(scores);
  const uint32_t D = D_, T = tokens;
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(pairs, 4, [&](uint64_t p0, uint64_t p1) {
      for (uint64_t p = p0; p < p1; ++p) ReferencePair(F, Cn, uint32_t(p), D, T, threshold, LA, M, S);
    });
  }, "dual_softmax");
}

}  // namespace pomona
