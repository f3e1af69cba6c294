#include "kernels/cloud/centre.h"

#include <algorithm>

namespace pomona {

namespace {
struct CentrePush {
  uint32_t nimages, min_points;
  static constexpr const char* kFields = "nimages min_points";
};
struct SumsPush {
  uint32_t nseg, min_points;
  static constexpr const char* kFields = "nseg min_points";
};
struct PackPush {
  uint32_t nseg;
  static constexpr const char* kFields = "nseg";
};
}  // namespace

Result<Centre> Centre::Create(std::shared_ptr<Context> ctx, uint32_t min_points) {
  Centre op;
  op.ctx_ = ctx;
  op.min_points_ = min_points;
  if (ctx->native()) return op;
  if (ctx->gpu_schedule()) {
    // A GPU's schedule: a workgroup per segment for the sums and the packing, an invocation per
    // image between them, instead of a workgroup per image for everything.
    POMONA_ASSIGN(op.sums_, Kernel::Create(ctx, KernelSpec::For<SumsPush>("centre_sums", 5, {op.wg_})));
    POMONA_ASSIGN(op.offsets_, Kernel::Create(ctx, KernelSpec::For<CentrePush>("centre_offsets", 5, {64u, 4096u})));
    POMONA_ASSIGN(op.pack_, Kernel::Create(ctx, KernelSpec::For<PackPush>("centre_pack", 7, {op.wg_, op.per_})));
  } else {
    POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<CentrePush>("centre", 9, {op.wg_, op.per_, 4096u})));
  }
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
  if (sums_) {
    if (L.nsegs > ctx_->caps().max_workgroup_count[0]) return Fail("centre: too many segments for one dispatch");
    POMONA_ASSIGN(std::shared_ptr<Buffer> sums, Buffer::Create(ctx_, std::max(L.nsegs, 1u) * 16ull));
    s.Keep(sums);
    s.Dispatch(*sums_, {BufferView(*L.segs), BufferView(pts), BufferView(keep), BufferView(kept), BufferView(*sums)},
               SumsPush{L.nsegs, min_points_}, L.nsegs, 1, 1, "centre_sums");
    s.Dispatch(*offsets_,
               {BufferView(*L.images), BufferView(kept), BufferView(*sums), BufferView(seg_out), BufferView(image_out)},
               CentrePush{L.nimages, min_points_}, DispatchGroups(L.nimages, 64), 1, 1, "centre_offsets");
    s.Dispatch(*pack_,
               {BufferView(*L.segs), BufferView(pts), BufferView(keep), BufferView(seg_out), BufferView(image_out),
                BufferView(out_pts), BufferView(out_inst)},
               PackPush{L.nsegs}, L.nsegs, 1, 1, "centre_pack");
    return {};
  }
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
