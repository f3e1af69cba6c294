// Discontinuity on the native CPU backend: the reference per image (3x3 windows and the closing
// need whole images), images across the thread pool.
#include "kernels/stereo/discontinuity.h"
#include "runtime/thread_pool.h"

namespace pomona {

Status Discontinuity::RecordNative(Stream& s, const Buffer& in, Buffer& out, uint32_t w, uint32_t h, uint32_t count,
                                   float ratio) const {
  const float* I = HostPtr<const float>(in);
  float* O = HostPtr<float>(out);
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool] {
    const uint64_t plane = uint64_t(w) * h;
    pool.ParallelFor(count, 1, [&](uint64_t i0, uint64_t i1) {
      for (uint64_t i = i0; i < i1; ++i) Reference(I + i * plane, O + i * plane, int(w), int(h), ratio);
    });
  }, "discontinuity");
  return {};
}

}  // namespace pomona
