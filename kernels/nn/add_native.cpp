// Add on the native CPU backend: contiguous slices across the thread pool.
#include "kernels/nn/add.h"
#include "runtime/thread_pool.h"

namespace pomona {

void Add::RecordNative(Stream& s, BufferView a, BufferView b, BufferView out, uint64_t n) const {
  const float* A = HostPtr<const float>(a);
  const float* Bv = HostPtr<const float>(b);
  float* O = HostPtr<float>(out);
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    pool.ParallelFor(n, 1 << 14, [&](uint64_t i0, uint64_t i1) {
      for (uint64_t i = i0; i < i1; ++i) O[i] = A[i] + Bv[i];
    });
  }, "add");
}

}  // namespace pomona
