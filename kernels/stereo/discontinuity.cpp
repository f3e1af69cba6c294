#include "kernels/stereo/discontinuity.h"

#include <algorithm>

#include "kernels/stereo/bilateral.h"
#include "runtime/schedule.h"

namespace pomona {

namespace {
struct DiscontinuityPush {
  uint32_t w, h, n;
  float ratio;
  static constexpr const char* kFields = "w h n ratio";
};
}  // namespace

Result<Discontinuity> Discontinuity::Create(std::shared_ptr<Context> ctx) {
  Discontinuity op;
  op.ctx_ = ctx;
  const Launch launch = LaunchFor(*ctx, {op.wg_, op.per_});  // by device type
  op.wg_ = launch.wg, op.per_ = launch.per;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<DiscontinuityPush>("discontinuity", 2, {op.wg_, op.per_})));
  return op;
}

Status Discontinuity::Record(Stream& s, const Buffer& in, Buffer& out, uint32_t w, uint32_t h, uint32_t count,
                             float ratio) const {
  const ImageBatch batch{w, h, count};
  POMONA_TRY(CheckImageBuffers("discontinuity", batch, {&in, &out}));
  if (s.native()) return RecordNative(s, in, out, w, h, count, ratio);
  const uint64_t per_group = uint64_t(wg_) * per_;
  return ForEachImageRun(*ctx_, "discontinuity", batch, per_group, [&](uint64_t i0, uint64_t c) {
    const uint64_t n = c * batch.plane();
    const DiscontinuityPush push{w, h, static_cast<uint32_t>(n), ratio};
    s.Dispatch(*kernel_, {batch.Images(in, i0, c), batch.Images(out, i0, c)}, push, DispatchGroups(n, per_group), 1, 1,
               "discontinuity");
  });
}

void Discontinuity::Reference(const float* in, float* out, int w, int h, float ratio, std::vector<uint8_t>* mask_out) {
  auto at = [&](int x, int y) -> float {
    if (x < 0 || x >= w || y < 0 || y >= h) return 0.f;
    const float v = in[y * w + x];
    return ValidDisparity(v) ? v : 0.f;
  };
  std::vector<uint8_t> disc(size_t(w) * h, 0), dil(size_t(w) * h, 0);
  const float hi_k = 1.f + ratio, lo_k = 1.f - ratio;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float v = at(x, y);
      if (!(v > 0.f)) continue;
      float mn = v, mx = v;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const float u = at(x + dx, y + dy);
          if (u > 0.f) mn = std::min(mn, u), mx = std::max(mx, u);
        }
      const float hi = hi_k * mn, lo = lo_k * mx;
      disc[y * w + x] = (v > hi || v < lo) ? 1 : 0;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t a = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int X = x + dx, Y = y + dy;
          if (X >= 0 && X < w && Y >= 0 && Y < h) a |= disc[Y * w + X];
        }
      dil[y * w + x] = a;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t c = 1;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int X = x + dx, Y = y + dy;
          if (X >= 0 && X < w && Y >= 0 && Y < h) c &= dil[Y * w + X];
        }
      const float v = at(x, y);
      out[y * w + x] = (c || !(v > 0.f)) ? 0.f : v;
    }
  if (mask_out) *mask_out = disc;
}

}  // namespace pomona
