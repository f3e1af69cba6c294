#include "pipeline/clouds/extract.h"

#include <algorithm>
#include <cstring>
#include <string>

namespace pomona {

Result<CloudExtractor> CloudExtractor::Create(std::shared_ptr<Context> ctx, const ExtractOptions& o) {
  CloudExtractor e;
  e.ctx_ = ctx;
  e.opt_ = o;
  POMONA_ASSIGN(auto bp, Backproject::Create(ctx));
  e.bp_ = std::make_shared<Backproject>(std::move(bp));
  POMONA_ASSIGN(auto vg, VoxelGrid::Create(ctx, o.leaf));
  e.vg_ = std::make_shared<VoxelGrid>(std::move(vg));
  POMONA_ASSIGN(auto ro, RadiusOutlier::Create(ctx, o.outlier_radius, o.outlier_neighbours));
  e.ro_ = std::make_shared<RadiusOutlier>(std::move(ro));
  POMONA_ASSIGN(auto mf, MedianFilter::Create(ctx, o.median_radius));
  e.mf_ = std::make_shared<MedianFilter>(std::move(mf));
  POMONA_ASSIGN(auto ce, Centre::Create(ctx, o.min_points));
  e.ce_ = std::make_shared<Centre>(std::move(ce));
  return e;
}

namespace {

// The image's size and where its disparity lies in it: the disparity is the whole image unless
// the image says otherwise (ExtractImage::region / image).
bool WholeImage(const ExtractImage& im) { return im.region.area() == 0 && im.image.area() == 0; }
cv::Size ImageSize(const ExtractImage& im) { return im.image.area() > 0 ? im.image : im.disparity.size(); }
cv::Rect DisparityRegion(const ExtractImage& im) {
  return WholeImage(im) ? cv::Rect(0, 0, im.disparity.cols, im.disparity.rows) : im.region;
}

}  // namespace

Result<std::vector<ImageClouds>> CloudExtractor::Run(const std::vector<ExtractImage>& images,
                                                     std::vector<KernelTiming>* timings) const {
  std::vector<uint32_t> per_image, capacity, ids;
  std::vector<uint32_t> pix;
  std::vector<float> disp;
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& im = images[i];
    const bool whole = WholeImage(im);
    if (whole && im.disparity.empty()) return Fail("extract: image " + std::to_string(i) + " has no disparity");
    if (!whole && im.disparity.size() != im.region.size())
      return Fail("extract: image " + std::to_string(i) + ": its disparity is not its region's size");
    if (im.pixels.size() != im.mask_ids.size()) return Fail("extract: one pixel list per mask id expected");
    if (!(im.camera.fx > 0) || !(im.camera.fy > 0) || !(im.camera.baseline != 0))
      return Fail("extract: image " + std::to_string(i) + " has no usable camera (f and baseline needed)");
    const cv::Size size = ImageSize(im);
    const uint32_t npix = static_cast<uint32_t>(size.area());
    per_image.push_back(static_cast<uint32_t>(im.pixels.size()));
    for (size_t m = 0; m < im.pixels.size(); ++m) {
      for (uint32_t p : im.pixels[m])
        if (p >= npix)
          return Fail("extract: mask " + std::to_string(im.mask_ids[m]) + " of image " + std::to_string(i) +
                      " has pixels outside the " + std::to_string(size.width) + "x" +
                      std::to_string(size.height) + " image");
      capacity.push_back(static_cast<uint32_t>(im.pixels[m].size()));
      ids.push_back(static_cast<uint32_t>(im.mask_ids[m]));
      pix.insert(pix.end(), im.pixels[m].begin(), im.pixels[m].end());
    }
  }
  CloudLayout L = CloudLayout::Build(per_image, capacity, ids);
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& im = images[i];
    auto& g = L.images[i];
    g.fx = float(im.camera.fx), g.fy = float(im.camera.fy), g.cx = float(im.camera.cx), g.cy = float(im.camera.cy);
    g.baseline = float(std::abs(im.camera.baseline)), g.doffs = float(im.camera.doffs), g.zmax = opt_.zmax;
    // Only the rows the masks' pixels lie in travel to the device, 0 outside the disparity's region.
    const cv::Size size = ImageSize(im);
    const cv::Rect region = DisparityRegion(im);
    const uint32_t W = uint32_t(size.width);
    uint32_t r0 = uint32_t(size.height), r1 = 0;
    for (const auto& mp : im.pixels)
      for (uint32_t p : mp) r0 = std::min(r0, p / W), r1 = std::max(r1, p / W + 1);
    if (r1 <= r0) r0 = r1 = 0;
    g.width = W, g.row_begin = r0, g.row_end = r1;
    g.disp_offset = static_cast<uint32_t>(disp.size());
    const size_t at = disp.size();
    disp.resize(at + size_t{W} * (r1 - r0), 0.f);
    const cv::Rect rows = cv::Rect(0, int(r0), int(W), int(r1 - r0)) & region;
    for (int y = rows.y; y < rows.y + rows.height; ++y)
      std::memcpy(disp.data() + at + size_t(y - int(r0)) * W + size_t(rows.x),
                  im.disparity.ptr<float>(y - region.y) + (rows.x - region.x), size_t(rows.width) * 4);
  }
  std::vector<ImageClouds> result(images.size());
  if (pix.empty()) {
    for (size_t i = 0; i < images.size(); ++i)
      for (int id : images[i].mask_ids) result[i].fruitlets.push_back({.mask_id = id});
    return result;
  }
  POMONA_ASSIGN(auto LB, CloudLayoutBuffers::Upload(ctx_, L));
  const uint64_t slots = L.slots, nseg = LB.nsegs, nimg = LB.nimages;
  POMONA_ASSIGN(auto dpix, Buffer::FromHost<uint32_t>(ctx_, pix));
  POMONA_ASSIGN(auto ddisp, Buffer::FromHost<float>(ctx_, disp));
  POMONA_ASSIGN(auto pts, Buffer::Create(ctx_, slots * 16));
  POMONA_ASSIGN(auto vox, Buffer::Create(ctx_, slots * 16));
  POMONA_ASSIGN(auto vcount, Buffer::Create(ctx_, nseg * 4));
  POMONA_ASSIGN(auto keep1, Buffer::Create(ctx_, slots * 4));
  POMONA_ASSIGN(auto keep2, Buffer::Create(ctx_, slots * 4));
  POMONA_ASSIGN(auto kept, Buffer::Create(ctx_, nseg * 4));
  POMONA_ASSIGN(auto med, Buffer::Create(ctx_, nseg * 16));
  POMONA_ASSIGN(auto opts, Buffer::Create(ctx_, slots * 16));
  POMONA_ASSIGN(auto oinst, Buffer::Create(ctx_, slots * 4));
  POMONA_ASSIGN(auto segout, Buffer::Create(ctx_, nseg * 16));
  POMONA_ASSIGN(auto imgout, Buffer::Create(ctx_, nimg * 16));
  POMONA_ASSIGN(auto ws, vg_->MakeWorkspace(LB));
  POMONA_ASSIGN(auto rws, ro_->MakeWorkspace(LB));
  POMONA_ASSIGN(auto s, Stream::Create(ctx_, {.timestamps = timings != nullptr}));
  POMONA_TRY(bp_->Record(*s, LB, *dpix, *ddisp, *pts));
  POMONA_TRY(vg_->Record(*s, LB, ws, *pts, *vox, *vcount));
  POMONA_TRY(ro_->Record(*s, LB, rws, *vox, *vcount, *keep1));
  POMONA_TRY(mf_->Record(*s, LB, *vox, *vcount, *keep1, *keep2, *kept, *med));
  POMONA_TRY(ce_->Record(*s, LB, *vox, *keep2, *kept, *opts, *oinst, *segout, *imgout));
  POMONA_TRY(s->Run());
  if (timings) *timings = s->timings();

  POMONA_ASSIGN(auto hpts, pts->Read<float>(slots * 4));
  POMONA_ASSIGN(auto hvc, vcount->Read<uint32_t>(nseg));
  POMONA_ASSIGN(auto hk1, keep1->Read<uint32_t>(slots));
  POMONA_ASSIGN(auto hkept, kept->Read<uint32_t>(nseg));
  POMONA_ASSIGN(auto hout, opts->Read<float>(slots * 4));
  POMONA_ASSIGN(auto hseg, segout->Read<uint32_t>(nseg * 4));
  POMONA_ASSIGN(auto himg, imgout->Read<float>(nimg * 4));
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& I = L.images[i];
    auto& R = result[i];
    R.offset = {himg[4 * i], himg[4 * i + 1], himg[4 * i + 2]};
    R.total_points = static_cast<size_t>(himg[4 * i + 3]);
    for (uint32_t j = 0; j < I.seg_count; ++j) {
      const uint32_t sj = I.first_seg + j;
      const auto& sg = L.segs[sj];
      FruitletCloud f;
      f.mask_id = static_cast<int>(sg.id);
      f.pixels = sg.capacity;
      for (uint32_t e = 0; e < sg.capacity; ++e) f.backprojected += hpts[4 * (sg.start + e) + 3] != 0.f;
      f.voxels = hvc[sj];
      for (uint32_t e = 0; e < sg.capacity; ++e) f.after_outliers += hk1[sg.start + e];
      f.kept = hkept[sj];
      f.has_cloud = hseg[4 * sj + 2] != 0;
      if (f.has_cloud) {
        const uint32_t o = hseg[4 * sj], n = hseg[4 * sj + 1];
        cv::Point3d sum(0, 0, 0), mn(1e30, 1e30, 1e30), mx(-1e30, -1e30, -1e30);
        for (uint32_t k = 0; k < n; ++k) {
          const float* q = hout.data() + 4 * (o + k);
          f.points.emplace_back(q[0], q[1], q[2]);
          sum += cv::Point3d(q[0], q[1], q[2]);
          mn = {std::min<double>(mn.x, q[0]), std::min<double>(mn.y, q[1]), std::min<double>(mn.z, q[2])};
          mx = {std::max<double>(mx.x, q[0]), std::max<double>(mx.y, q[1]), std::max<double>(mx.z, q[2])};
        }
        f.centroid = sum * (1.0 / std::max<uint32_t>(n, 1));
        f.min = mn, f.max = mx;
      }
      R.fruitlets.push_back(std::move(f));
    }
  }
  return result;
}

}  // namespace pomona
