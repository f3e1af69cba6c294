#include "kernels/cloud/backproject.h"

#include <algorithm>
#include <cmath>
#include "runtime/schedule.h"

namespace pomona {

namespace {
struct BackprojectPush {
  uint32_t n;
  static constexpr const char* kFields = "n";
};
}  // namespace

Result<Backproject> Backproject::Create(std::shared_ptr<Context> ctx) {
  Backproject op;
  op.ctx_ = ctx;
  const Launch launch = LaunchFor(*ctx, {op.wg_, op.per_});  // by device type
  op.wg_ = launch.wg, op.per_ = launch.per;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<BackprojectPush>("backproject", 6, {op.wg_, op.per_})));
  return op;
}

Status Backproject::Record(Stream& s, const CloudLayoutBuffers& L, const Buffer& pix, const Buffer& disp,
                           Buffer& pts) const {
  POMONA_TRY(CheckCloudRange(*ctx_, L.slots, 16, "backproject"));
  if (disp.bytes() > ctx_->storage_range())
    return Fail("backproject: the batch's disparity images exceed one storage binding; use fewer images");
  if (pix.bytes() < uint64_t(L.slots) * 4 || pts.bytes() < uint64_t(L.slots) * 16)
    return Fail("backproject: buffers smaller than the layout's " + std::to_string(L.slots) + " slots");
  const uint64_t per_group = uint64_t(wg_) * per_;
  const uint32_t n = L.slots;
  if (n == 0) return {};
  if (s.native()) return RecordNative(s, L, pix, disp, pts);
  s.Dispatch(*kernel_, {BufferView(*L.images), BufferView(*L.segs), BufferView(*L.seg_of), BufferView(pix),
                        BufferView(disp), BufferView(pts)},
             BackprojectPush{n}, DispatchGroups(n, per_group), 1, 1, "backproject");
  return {};
}

bool Backproject::Reference(const CloudImageGpu& im, float d, uint32_t px, float xyz[3]) {
  uint32_t at = 0;
  if (!PackedIndex(im, px, &at)) return false;
  if (!(d > 0.f) || std::isinf(d)) return false;
  const float dd = d + im.doffs;
  const float fb = im.fx * im.baseline;
  const float lim = im.zmax * dd;
  if (!(dd > 0.f) || fb > lim) return false;
  const uint32_t v = px / im.width, u = px - v * im.width;
  const float z = fb / dd;
  xyz[0] = (float(u) - im.cx) * z / im.fx;
  xyz[1] = (float(v) - im.cy) * z / im.fy;
  xyz[2] = z;
  return true;
}

}  // namespace pomona
