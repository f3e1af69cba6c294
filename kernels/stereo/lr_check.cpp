#include "kernels/stereo/lr_check.h"

#include <algorithm>
#include <cmath>

#include "kernels/stereo/bilateral.h"
#include "runtime/schedule.h"

namespace pomona {

namespace {
struct LrCheckPush {
  uint32_t w, h, n;
  float max_diff;
  static constexpr const char* kFields = "w h n max_diff";
};
}  // namespace

Result<LrCheck> LrCheck::Create(std::shared_ptr<Context> ctx) {
  LrCheck op;
  op.ctx_ = ctx;
  const Launch launch = LaunchFor(*ctx, {op.wg_, op.per_});  // by device type
  op.wg_ = launch.wg, op.per_ = launch.per;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<LrCheckPush>("lr_check", 3, {op.wg_, op.per_})));
  return op;
}

Status LrCheck::Record(Stream& s, const Buffer& left, const Buffer& right, Buffer& out, uint32_t w, uint32_t h,
                       uint32_t count, float max_diff) const {
  const ImageBatch batch{w, h, count};
  POMONA_TRY(CheckImageBuffers("lr_check", batch, {&left, &right, &out}));
  if (s.native()) return RecordNative(s, left, right, out, w, h, count, max_diff);
  const uint64_t per_group = uint64_t(wg_) * per_;
  return ForEachImageRun(*ctx_, "lr_check", batch, per_group, [&](uint64_t i0, uint64_t c) {
    const uint64_t n = c * batch.plane();
    const LrCheckPush push{w, h, static_cast<uint32_t>(n), max_diff};
    s.Dispatch(*kernel_, {batch.Images(left, i0, c), batch.Images(right, i0, c), batch.Images(out, i0, c)}, push,
               DispatchGroups(n, per_group), 1, 1, "lr_check");
  });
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
