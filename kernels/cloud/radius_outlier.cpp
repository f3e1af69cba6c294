#include "kernels/cloud/radius_outlier.h"

#include <algorithm>
#include <cmath>
#include "runtime/schedule.h"

namespace pomona {

namespace {
struct RadiusPush {
  uint32_t n;
  float r2;
  uint32_t need;
  float inv;
  static constexpr const char* kFields = "n r2 need inv";
};
}  // namespace

float RadiusOutlier::Threshold(double radius) {
  const double r2 = radius * radius;
  float f = static_cast<float>(r2);
  while (static_cast<double>(f) > r2) f = std::nextafter(f, 0.f);
  return f;
}

Result<RadiusOutlier> RadiusOutlier::Create(std::shared_ptr<Context> ctx, double radius, int min_neighbours) {
  if (!(radius > 0) || min_neighbours < 0) return Fail("radius_outlier: radius must be > 0 and the count >= 0");
  RadiusOutlier op;
  op.ctx_ = ctx;
  op.r2_ = Threshold(radius);
  op.need_ = static_cast<uint32_t>(min_neighbours) + 1;
  // Float rounding lets a counted pair lie a few ulp beyond the radius; 1% keeps it within one cell.
  op.inv_cell_ = static_cast<float>(1.0 / (radius * 1.01));
  const Launch launch = LaunchFor(*ctx, {op.wg_, op.per_});  // by device type
  op.wg_ = launch.wg, op.per_ = launch.per;
  POMONA_ASSIGN(op.insert_, Kernel::Create(ctx, KernelSpec::For<RadiusPush>("radius_outlier", 7, {op.wg_, op.per_, 0})));
  POMONA_ASSIGN(op.count_, Kernel::Create(ctx, KernelSpec::For<RadiusPush>("radius_outlier", 7, {op.wg_, op.per_, 1})));
  return op;
}

Result<RadiusWorkspace> RadiusOutlier::MakeWorkspace(const CloudLayoutBuffers& L) const {
  RadiusWorkspace ws;
  if (ctx_->native()) return ws;  // the native grid lives in each task
  POMONA_ASSIGN(ws.cells, Buffer::Create(ctx_, std::max<uint64_t>(1, L.table_slots) * 8));
  POMONA_ASSIGN(ws.next, Buffer::Create(ctx_, std::max<uint64_t>(1, L.slots) * 4));
  return ws;
}

Status RadiusOutlier::Record(Stream& s, const CloudLayoutBuffers& L, RadiusWorkspace& ws, const Buffer& pts,
                             const Buffer& counts, Buffer& keep) const {
  POMONA_TRY(CheckCloudRange(*ctx_, L.slots, 16, "radius_outlier"));
  if (pts.bytes() < uint64_t(L.slots) * 16 || keep.bytes() < uint64_t(L.slots) * 4 || counts.bytes() < L.nsegs * 4ull)
    return Fail("radius_outlier: buffers smaller than the layout");
  if (L.slots == 0) return {};
  if (s.native()) return RecordNative(s, L, pts, counts, keep);
  const uint64_t per_group = uint64_t(wg_) * per_;
  if (!ws.cells || !ws.next || ws.cells->bytes() < uint64_t(L.table_slots) * 8 || ws.next->bytes() < uint64_t(L.slots) * 4)
    return Fail("radius_outlier: workspace not made for this layout");
  const RadiusPush push{L.slots, r2_, need_, inv_cell_};
  s.Fill(*ws.cells, 0xFFFFFFFFu);
  for (const Kernel* k : {insert_.get(), count_.get()})
    s.Dispatch(*k, {BufferView(*L.segs), BufferView(*L.seg_of), BufferView(pts), BufferView(counts), BufferView(*ws.cells),
                    BufferView(*ws.next), BufferView(keep)},
               push, DispatchGroups(L.slots, per_group), 1, 1, k == insert_.get() ? "radius_insert" : "radius_outlier");
  return {};
}

std::vector<uint8_t> RadiusOutlier::Reference(const float* p, size_t n, double radius, int min_neighbours) {
  const float r2 = Threshold(radius);
  std::vector<uint8_t> keep(n, 0);
  for (size_t i = 0; i < n; ++i) {
    int c = 0;
    for (size_t j = 0; j < n; ++j) {
      const float dx = p[4 * i] - p[4 * j], dy = p[4 * i + 1] - p[4 * j + 1], dz = p[4 * i + 2] - p[4 * j + 2];
      float d2 = dx * dx;
      d2 = d2 + dy * dy;
      d2 = d2 + dz * dz;
      c += d2 <= r2;
    }
    keep[i] = c >= min_neighbours + 1;
  }
  return keep;
}

}  // namespace pomona
