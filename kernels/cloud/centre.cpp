#include "kernels/cloud/centre.h"

namespace pomona {

namespace {
struct CentrePush {
  uint32_t nimages, min_points;
  static constexpr const char* kFields = "nimages min_points";
};
}  // namespace

Result<Centre> Centre::Create(std::shared_ptr<Context> ctx, uint32_t min_points) {
  Centre op;
  op.ctx_ = ctx;
  op.min_points_ = min_points;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<CentrePush>("centre", 9, {op.wg_, op.per_, 4096u})));
  return op;
}

Status Centre::Record(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& keep, const Buffer& kept,
                      Buffer& out_pts, Buffer& out_inst, Buffer& seg_out, Buffer& image_out) const {
  POMONA_TRY(CheckCloudRange(*ctx_, L.slots, 16, "centre"));
  if (L.nimages == 0) return {};
  if (L.nimages > ctx_->caps().max_workgroup_count[0]) return Fail("centre: too many images for one dispatch");
  if (out_pts.bytes() < L.slots * 16ull || out_inst.bytes() < L.slots * 4ull || seg_out.bytes() < L.nsegs * 16ull ||
      image_out.bytes() < L.nimages * 16ull)
    return Fail("centre: buffers smaller than the layout");
  if (s.native()) return RecordNative(s, L, pts, keep, kept, out_pts, out_inst, seg_out, image_out);
  const CentrePush push{L.nimages, min_points_};
  s.Dispatch(*kernel_,
             {BufferView(*L.images), BufferView(*L.segs), BufferView(pts), BufferView(keep), BufferView(kept),
              BufferView(out_pts), BufferView(out_inst), BufferView(seg_out), BufferView(image_out)},
             push, L.nimages, 1, 1, "centre");
  return {};
}

Centre::ImageResult Centre::Reference(const std::vector<CloudSegmentGpu>& segs, uint32_t first, uint32_t count,
                                      const float* p, const uint32_t* keep, uint32_t min_points) {
  ImageResult r;
  double sum[3] = {0, 0, 0};
  size_t n = 0;
  for (uint32_t j = 0; j < count; ++j) {
    const auto& s = segs[first + j];
    size_t k = 0;
    for (uint32_t e = 0; e < s.capacity; ++e) k += keep[s.start + e] != 0;
    r.has_cloud.push_back(k >= min_points);
    if (k < min_points) continue;
    for (uint32_t e = 0; e < s.capacity; ++e)
      if (keep[s.start + e])
        for (int a = 0; a < 3; ++a) sum[a] += p[4 * (s.start + e) + a];
    n += k;
  }
  if (n)
    for (int a = 0; a < 3; ++a) r.offset[a] = sum[a] / double(n);
  for (uint32_t j = 0; j < count; ++j) {
    const auto& s = segs[first + j];
    if (!r.has_cloud[j]) continue;
    for (uint32_t e = 0; e < s.capacity; ++e)
      if (keep[s.start + e]) {
        const float* q = p + 4 * (s.start + e);
        r.points.push_back({float(q[0] - r.offset[0]), float(q[1] - r.offset[1]), float(q[2] - r.offset[2])});
        r.instance.push_back(int(s.id));
      }
  }
  return r;
}

}  // namespace pomona
