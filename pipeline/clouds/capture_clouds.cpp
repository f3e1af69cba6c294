#include "pipeline/clouds/capture_clouds.h"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <string>

#include "pipeline/apriltag.h"
#include "runtime/ms_since.h"
#include "runtime/thread_pool.h"

namespace pomona {
namespace {

using Clock = std::chrono::steady_clock;

// Refinement runs on the masks' boxes grown by what the filters read around a mask pixel: the
// discontinuity filter looks 3 px out (3x3 extrema, then a 3x3 closing) at bilateral outputs
// whose windows reach radius px further, so those outputs are the full frame's (the colour
// table's range is the region's valid pixels). With the left-right check the region also
// reaches left by the largest disparity in it, where the right view's pixels lie.
// Returns the region; `need` gets the masks' grown boxes inside it (the leftward reach only
// carries right-view pixels, so its left-view pixels are set invalid and cost nothing).
cv::Rect RefineRegion(const std::vector<cv::Rect>& boxes, const cv::Mat1f& left, cv::Rect left_at, bool has_right,
                      const RefineOptions& o, cv::Size size, cv::Rect* need) {
  const int margin = (o.bilateral ? o.bilateral_params.diameter / 2 : 0) + (o.discontinuity ? 3 : 0) + 1;
  cv::Rect r = MaskRegion(boxes, margin, size);
  *need = r;
  if (r.area() == 0 || !has_right || !o.lr_check) return r;
  float dmax = 0;
  const cv::Rect seen = r & left_at;  // the left view is 0 elsewhere
  const cv::Mat1f sub = seen.area() > 0 ? left(seen - left_at.tl()) : cv::Mat1f();
  for (int y = 0; y < sub.rows; ++y)
    for (int x = 0; x < sub.cols; ++x)
      if (ValidDisparity(sub(y, x))) dmax = std::max(dmax, sub(y, x));
  const int reach = std::min(r.x, static_cast<int>(std::ceil(dmax)) + 1);
  r.x -= reach, r.width += reach;
  return r;
}

// The host half of a capture: checks, the semi-global front end on the masks' region (unless
// the capture brings its disparity) and the AprilTag. Captures run this on all cores at once.
struct HostStage {
  cv::Mat1f left, right;       // the views over left_at and right_at of the image (0 elsewhere)
  cv::Rect left_at, right_at;
  cv::Rect roi;     // the matcher's region (masks' boxes + roi_margin)
  cv::Rect refine;  // the refinement's region (see RefineRegion)
  cv::Rect need;    // the part of it whose disparities the filters read (the rest is 0)
  std::vector<std::vector<uint32_t>> pixels;  // per mask, its pixels as y * width + x
  bool computed = false;
  std::optional<int> tag_id;
  double stereo_ms = 0, tag_ms = 0;
};

Result<HostStage> RunHostStage(const Capture& c, const CaptureCloudOptions& opt, bool detect_tag) {
  const std::string who = c.name.empty() ? std::string("capture") : c.name;
  if (!c.camera) return Fail(who + ": no camera_info, cannot triangulate");
  const int w = c.width(), h = c.height();
  for (const auto& m : c.masks) {
    if (m.image != cv::Size(w, h))
      return Fail(who + "/masks.json: mask " + std::to_string(m.id) + " is " + std::to_string(m.image.width) + "x" +
                  std::to_string(m.image.height) + ", the images are " + std::to_string(w) + "x" + std::to_string(h));
    if (!m.BoxInImage())
      return Fail(who + "/masks.json: mask " + std::to_string(m.id) + "'s box is not inside the image");
  }
  HostStage hs;
  std::vector<cv::Rect> boxes;
  for (const auto& m : c.masks) {
    boxes.push_back(m.bbox);
    std::vector<uint32_t> px;
    for (const auto& p : m.Pixels()) px.push_back(uint32_t(p.y) * w + uint32_t(p.x));
    hs.pixels.push_back(std::move(px));
  }
  hs.roi = MaskRegion(boxes, opt.roi_margin, {w, h});
  const auto t_stereo = Clock::now();
  if (!c.disparity.empty()) {
    if (c.disparity.cols != w || c.disparity.rows != h)
      return Fail(who + "/disparity.pfm: " + std::to_string(c.disparity.cols) + "x" + std::to_string(c.disparity.rows) +
                  ", the images are " + std::to_string(w) + "x" + std::to_string(h));
    hs.left = c.disparity;
    hs.left_at = cv::Rect(0, 0, w, h);
  } else {
    if (c.left.empty() || c.right.empty()) return Fail(who + ": no disparity.pfm and no stereo pair to compute one");
    if (hs.roi.area() == 0) {
      // no masks: nothing to match (the views stay empty, 0 everywhere)
    } else if (const int need = std::min(h, hs.roi.y + hs.roi.height + CensusSgm::kWindowRows);
               c.right_rows >= 0 && c.right_rows < need) {
      return Fail(who + "/right.png: decoded to row " + std::to_string(c.right_rows) + ", the matcher needs " +
                  std::to_string(need) + " (CaptureFiles::right_rows_past_masks is below the roi margin)");
    } else {
      DisparityBand band = BandFromRig(c.camera->f(), c.camera->baseline(), opt.z_near, opt.z_far);
      if (opt.narrow_band) {
        std::vector<cv::Point> px;  // every 4th mask pixel is plenty for percentiles
        for (const auto& mp : hs.pixels)
          for (size_t k = 0; k < mp.size(); k += 4) px.emplace_back(int(mp[k] % w), int(mp[k] / w));
        band = NarrowBand(c.left, c.right, hs.roi, band, px, opt.sgbm);
      }
      POMONA_ASSIGN(auto views, MatchBandRegion(c.left, c.right, hs.roi, band, opt.sgbm, opt.refine.lr_check));
      hs.left = std::move(views.left);
      hs.right = std::move(views.right);
      hs.left_at = views.left_at;
      hs.right_at = views.right_at;
      hs.computed = true;
    }
  }
  hs.stereo_ms = MsSince(t_stereo);
  hs.refine = RefineRegion(boxes, hs.left, hs.left_at, !hs.right.empty(), opt.refine, {w, h}, &hs.need);
  // A disparity file must hold a valid pixel, and so must the matcher's output. A capture with no
  // masks and no file has nothing to match and extracts to no clouds.
  if (!c.disparity.empty() || hs.computed) {
    int valid = 0;
    for (int y = 0; y < hs.left.rows && !valid; ++y) {
      const float* r = hs.left.ptr<float>(y);
      for (int x = 0; x < hs.left.cols; ++x) valid += ValidDisparity(r[x]);
    }
    if (valid == 0)
      return Fail(who + (hs.computed ? ": the matcher found no valid disparity in the masks' region"
                                     : "/disparity.pfm: every pixel is invalid (<= 0 or non-finite)"));
  }
  if (detect_tag && !c.left.empty()) {
    const auto t_tag = Clock::now();
    hs.tag_id = CaptureTagId(c.left);
    hs.tag_ms = MsSince(t_tag);
  }
  return hs;
}

// The device half: refinement of the refinement region, the disparity over it (0 outside).
Result<cv::Mat1f> Refine(DisparityRefiner& refiner, const HostStage& hs) {
  cv::Mat1f l(hs.refine.size(), 0.f);
  ViewIn(hs.left, hs.left_at, hs.need).copyTo(l(hs.need - hs.refine.tl()));
  std::vector<cv::Mat1f> ls = {l}, rs;
  if (!hs.right.empty()) rs.push_back(ViewIn(hs.right, hs.right_at, hs.refine).clone());
  POMONA_ASSIGN(auto refined, refiner.Run(ls, rs));
  return refined[0];
}

bool NeedsRefinement(const HostStage& hs, const CaptureCloudOptions& opt) {
  return opt.refine_disparity && hs.refine.area() > 0;
}

}  // namespace

Result<cv::Mat1f> CaptureDisparity(const std::shared_ptr<Context>& ctx, const Capture& c,
                                   const CaptureCloudOptions& opt, bool* computed) {
  POMONA_ASSIGN(auto hs, RunHostStage(c, opt, false));
  if (computed) *computed = hs.computed;
  const cv::Rect whole(0, 0, c.width(), c.height());
  if (!NeedsRefinement(hs, opt)) return ViewIn(hs.left, hs.left_at, whole);
  POMONA_ASSIGN(auto refiner, DisparityRefiner::Create(ctx, opt.refine));
  POMONA_ASSIGN(auto refined, Refine(refiner, hs));
  return ViewIn(refined, hs.refine, whole);
}

Result<CaptureExtractor> CaptureExtractor::Create(std::shared_ptr<Context> ctx, const CaptureCloudOptions& opt) {
  CaptureExtractor e;
  e.ctx_ = ctx;
  e.opt_ = opt;
  if (opt.refine_disparity) {
    POMONA_ASSIGN(auto r, DisparityRefiner::Create(ctx, opt.refine));
    e.refiner_ = std::make_shared<DisparityRefiner>(std::move(r));
  }
  POMONA_ASSIGN(auto x, CloudExtractor::Create(ctx, opt.extract));
  e.extractor_ = std::make_shared<CloudExtractor>(std::move(x));
  return e;
}

Result<std::vector<CaptureClouds>> ExtractCaptures(const std::shared_ptr<Context>& ctx,
                                                   const std::vector<const Capture*>& captures,
                                                   const CaptureCloudOptions& opt) {
  POMONA_ASSIGN(auto e, CaptureExtractor::Create(ctx, opt));
  return e.Run(captures);
}

Result<std::vector<CaptureClouds>> CaptureExtractor::Run(const std::vector<const Capture*>& captures,
                                                         ExtractRunTimes* times) const {
  const auto t_host = Clock::now();
  const CaptureCloudOptions& opt = opt_;
  const size_t n = captures.size();
  for (const Capture* c : captures)
    if (c->IsScan()) return Fail(c->name + ": a scan capture has clouds already, nothing to extract");
  // Host stages of every capture on all cores; the device stages after, in capture order.
  std::vector<std::optional<Result<HostStage>>> host(n);
  ForEachOnCores(n, [&](size_t i) { host[i].emplace(RunHostStage(*captures[i], opt, opt.detect_tag)); });
  const auto t_device = Clock::now();
  if (times) times->host_ms += std::chrono::duration<double, std::milli>(t_device - t_host).count();

  std::vector<CaptureClouds> out(n);
  std::vector<ExtractImage> images;
  for (size_t i = 0; i < n; ++i) {
    const Capture& c = *captures[i];
    if (!host[i]->ok()) return Fail(host[i]->error());
    HostStage& hs = host[i]->value();
    out[i].computed_disparity = hs.computed;
    out[i].tag_id = hs.tag_id;
    out[i].times.stereo_ms = hs.stereo_ms;
    out[i].times.tag_ms = hs.tag_ms;
    out[i].disparity = hs.left;
    out[i].disparity_region = hs.left_at;
    if (NeedsRefinement(hs, opt)) {
      const auto t_refine = Clock::now();
      POMONA_ASSIGN(out[i].disparity, Refine(*refiner_, hs));
      out[i].disparity_region = hs.refine;
      out[i].times.refine_ms = MsSince(t_refine);
    }
    ExtractImage im;
    im.camera = {c.camera->f(), c.camera->P[5], c.camera->cx(), c.camera->cy(), c.camera->baseline(), 0.0};
    im.disparity = out[i].disparity;
    im.region = out[i].disparity_region;
    im.image = {c.width(), c.height()};
    for (const auto& m : c.masks) {
      out[i].detections.push_back(m.id);
      im.mask_ids.push_back(m.id);
    }
    im.pixels = std::move(hs.pixels);
    images.push_back(std::move(im));
  }
  const auto t_clouds = Clock::now();
  POMONA_ASSIGN(auto clouds, extractor_->Run(images));
  const double clouds_ms = MsSince(t_clouds) / double(std::max<size_t>(n, 1));  // one batch for all
  for (size_t i = 0; i < n; ++i) {
    out[i].clouds = std::move(clouds[i]);
    out[i].times.clouds_ms = clouds_ms;
  }
  if (times) times->device_ms += MsSince(t_device);
  return out;
}

}  // namespace pomona
