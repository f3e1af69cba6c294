#include "kernels/lr_check.h"

#include <algorithm>
#include <cmath>

#include "kernels/bilateral.h"

namespace pomona {

Result<LrCheck> LrCheck::Create(std::shared_ptr<Context> ctx) {
  LrCheck op;
  op.ctx_ = ctx;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, {"lr_check", 3, 16, {op.wg_, op.per_}}));
  return op;
}

Status LrCheck::Record(Stream& s, const Buffer& left, const Buffer& right, Buffer& out, uint32_t w, uint32_t h,
                       uint32_t count, float max_diff) const {
  const uint64_t plane = uint64_t(w) * h;
  POMONA_TRY(CheckImageBuffers("lr_check", w, h, count, {&left, &right, &out}));
  if (s.native()) return RecordNative(s, left, right, out, w, h, count, max_diff);
  const uint64_t per_group = uint64_t(wg_) * per_;
  POMONA_ASSIGN(const uint64_t imgs, ImagesPerDispatch(*ctx_, "lr_check", plane, per_group));
  for (uint64_t i0 = 0; i0 < count; i0 += imgs) {
    const uint64_t c = std::min<uint64_t>(imgs, count - i0), n = c * plane;
    struct {
      uint32_t w, h, n;
      float max_diff;
    } push{w, h, static_cast<uint32_t>(n), max_diff};
    s.Dispatch(*kernel_,
               {BufferView(left, i0 * plane * 4, n * 4), BufferView(right, i0 * plane * 4, n * 4),
                BufferView(out, i0 * plane * 4, n * 4)},
               push, static_cast<uint32_t>((n + per_group - 1) / per_group), 1, 1, "lr_check");
  }
  return {};
}

void LrCheck::Reference(const float* left, const float* right, float* out, int w, int h, float max_diff) {
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = left[y * w + x];
      float o = 0.f;
      if (ValidDisparity(d)) {
        const float xr = std::floor(float(x) - d + 0.5f);
        if (xr >= 0.f && xr < float(w)) {
          const float d2 = right[y * w + int(xr)];
          if (ValidDisparity(d2) && std::abs(d - d2) <= max_diff) o = d;
        }
      }
      out[y * w + x] = o;
    }
}

}  // namespace pomona
