// LrCheck on the native CPU backend: rows are independent, so bands of rows of every image
// go through the reference across the thread pool.
#include "kernels/stereo/lr_check.h"
#include "runtime/thread_pool.h"

namespace pomona {

Status LrCheck::RecordNative(Stream& s, const Buffer& left, const Buffer& right, Buffer& out, uint32_t w, uint32_t h,
                             uint32_t count, float max_diff) const {
  const float* L = HostPtr<const float>(left);
  const float* R = HostPtr<const float>(right);
  float* O = HostPtr<float>(out);
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint64_t rows = uint64_t{count} * h;
    pool.ParallelFor(rows, 32, [&](uint64_t r0, uint64_t r1) {
      Reference(L + r0 * w, R + r0 * w, O + r0 * w, int(w), int(r1 - r0), max_diff);
    });
  }, "lr_check");
  return {};
}

}  // namespace pomona
