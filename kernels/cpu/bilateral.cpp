// Bilateral on the native CPU backend: the reference's rule with the caller's colour tables,
// bands of rows of every image across the thread pool.
#include "kernels/bilateral.h"
#include "runtime/thread_pool.h"

namespace pomona {

Status Bilateral::RecordNative(Stream& s, const Buffer& src, const Buffer& lut, const Buffer& scale, Buffer& dst,
                               uint32_t w, uint32_t h, uint32_t count) const {
  const float* S = HostPtr<const float>(src);
  const float* L = HostPtr<const float>(lut);
  const float* Sc = HostPtr<const float>(scale);
  float* D = HostPtr<float>(dst);
  ThreadPool& pool = ctx_->pool();
  s.Host([=, &pool, taps = Taps()] {
    constexpr uint32_t kBand = 16;  // rows per task
    const uint32_t bands = (h + kBand - 1) / kBand;
    const uint64_t plane = uint64_t(w) * h;
    pool.ParallelFor(uint64_t{count} * bands, 1, [&](uint64_t t0, uint64_t t1) {
      for (uint64_t t = t0; t < t1; ++t) {
        const uint64_t img = t / bands;
        const int y0 = int((t % bands) * kBand), y1 = std::min<int>(int(h), y0 + int(kBand));
        FilterRows(S + img * plane, D + img * plane, int(w), int(h), y0, y1, taps, L + img * kLutStride, Sc[img]);
      }
    });
  }, "bilateral");
  return {};
}

}  // namespace pomona
