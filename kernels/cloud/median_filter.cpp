#include "kernels/cloud/median_filter.h"

#include <algorithm>

namespace pomona {

namespace {
struct MedianPush {
  uint32_t nseg;
  float r2;
  static constexpr const char* kFields = "nseg r2";
};
struct SelectPush {
  uint32_t nseg;
  static constexpr const char* kFields = "nseg";
};
struct ApplyPush {
  uint32_t n;
  float r2;
  static constexpr const char* kFields = "n r2";
};
}  // namespace

Result<MedianFilter> MedianFilter::Create(std::shared_ptr<Context> ctx, double radius) {
  if (!(radius > 0)) return Fail("median_filter: radius must be > 0");
  MedianFilter op;
  op.ctx_ = ctx;
  op.r2_ = static_cast<float>(radius * radius);
  if (ctx->native()) return op;
  if (ctx->gpu_schedule()) {
    // A GPU's schedule: a workgroup per (segment, axis) for the medians, then every point at once.
    POMONA_ASSIGN(op.select_, Kernel::Create(ctx, KernelSpec::For<SelectPush>("median_filter_select", 5, {op.wg_, 1u})));
    POMONA_ASSIGN(op.apply_, Kernel::Create(ctx, KernelSpec::For<ApplyPush>("median_filter_apply", 8, {op.wg_, 4u})));
  } else {
    POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<MedianPush>("median_filter", 7, {op.wg_, op.per_})));
  }
  return op;
}

Status MedianFilter::Record(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts,
                            const Buffer& keep_in, Buffer& keep_out, Buffer& kept, Buffer& medians) const {
  POMONA_TRY(CheckCloudRange(*ctx_, L.slots, 16, "median_filter"));
  if (L.nsegs == 0) return {};
  if (L.nsegs > ctx_->caps().max_workgroup_count[0]) return Fail("median_filter: too many segments for one dispatch");
  if (kept.bytes() < L.nsegs * 4ull || medians.bytes() < L.nsegs * 16ull || keep_out.bytes() < L.slots * 4ull)
    return Fail("median_filter: buffers smaller than the layout");
  if (s.native()) return RecordNative(s, L, pts, counts, keep_in, keep_out, kept, medians);
  if (select_) {
    if (uint64_t{L.nsegs} * 3 > ctx_->caps().max_workgroup_count[0])
      return Fail("median_filter: too many segments for one dispatch");
    s.Fill(kept, 0u, L.nsegs * 4ull);
    s.Dispatch(*select_,
               {BufferView(*L.segs), BufferView(pts), BufferView(counts), BufferView(keep_in), BufferView(medians)},
               SelectPush{L.nsegs}, L.nsegs * 3, 1, 1, "median_filter_select");
    s.Dispatch(*apply_,
               {BufferView(*L.segs), BufferView(*L.seg_of), BufferView(pts), BufferView(counts), BufferView(keep_in),
                BufferView(medians), BufferView(keep_out), BufferView(kept)},
               ApplyPush{L.slots, r2_}, DispatchGroups(L.slots, wg_, 4), 1, 1, "median_filter_apply");
    return {};
  }
  const MedianPush push{L.nsegs, r2_};
  s.Dispatch(*kernel_,
             {BufferView(*L.segs), BufferView(pts), BufferView(counts), BufferView(keep_in), BufferView(keep_out),
              BufferView(kept), BufferView(medians)},
             push, L.nsegs, 1, 1, "median_filter");
  return {};
}

std::vector<uint8_t> MedianFilter::Reference(const float* p, const uint32_t* keep_in, size_t n, double radius,
                                             std::array<float, 3>* median) {
  std::vector<uint8_t> keep(n, 0);
  std::array<float, 3> m{0, 0, 0};
  std::vector<float> v;
  for (int a = 0; a < 3; ++a) {
    v.clear();
    for (size_t i = 0; i < n; ++i)
      if (keep_in[i]) v.push_back(p[4 * i + a]);
    if (v.empty()) break;
    const size_t k = (v.size() - 1) / 2;
    std::nth_element(v.begin(), v.begin() + k, v.end());
    float med = v[k];
    if (v.size() % 2 == 0) {
      const float hi = *std::min_element(v.begin() + k + 1, v.end());
      med = (med + hi) * 0.5f;
    }
    m[a] = med;
  }
  const float r2 = static_cast<float>(radius * radius);
  for (size_t i = 0; i < n; ++i) {
    if (!keep_in[i]) continue;
    const float dx = p[4 * i] - m[0], dy = p[4 * i + 1] - m[1], dz = p[4 * i + 2] - m[2];
    float d2 = dx * dx;
    d2 = d2 + dy * dy;
    d2 = d2 + dz * dz;
    keep[i] = d2 <= r2;
  }
  if (median) *median = m;
  return keep;
}

}  // namespace pomona
