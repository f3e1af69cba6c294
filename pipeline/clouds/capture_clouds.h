// From captures to fruitlet clouds: the disparity (the capture's own disparity.pfm, else the
// semi-global front end on the masks' region), refinement on the device (bilateral, left-right
// check when the front end made it, discontinuity), the capture's AprilTag, and the clouds of
// every fruitlet of every capture in one dispatch sequence.
#pragma once
#include <memory>
#include <optional>
#include <vector>

#include "pomona/capture.h"
#include "pipeline/clouds/extract.h"
#include "pipeline/stereo/refine.h"
#include "pipeline/stereo/sgbm.h"

namespace pomona {

struct CaptureCloudOptions {
  ExtractOptions extract;
  RefineOptions refine;
  bool refine_disparity = true;
  int roi_margin = 48;                  // px around the masks' boxes for the matcher
  double z_near = 0.15, z_far = 0.5;    // working distance (m) for the disparity band
  bool narrow_band = true;              // narrow it to the masks' depths first (NarrowBand)
  bool detect_tag = true;
  SgbmOptions sgbm;
};

// Wall time of each stage for one capture (the cloud filters run for a whole batch in one
// submission; each capture is given its share). The host stages of a batch's captures run in
// parallel, so their times add up to more than the batch's wall time.
struct ExtractTimes {
  double stereo_ms = 0, refine_ms = 0, tag_ms = 0, clouds_ms = 0;
};

struct CaptureClouds {
  ImageClouds clouds;
  std::optional<int> tag_id;
  std::vector<int> detections;  // every mask id, in masks.json order
  bool computed_disparity = false;
  cv::Mat1f disparity;          // the refined disparity the clouds come from, over disparity_region
  cv::Rect disparity_region;    // of the image (0 outside it; empty for a capture without masks)
  ExtractTimes times;
};

// Disparity for one capture (see above); `computed` tells whether the front end made it.
Result<cv::Mat1f> CaptureDisparity(const std::shared_ptr<Context>& ctx, const Capture& c,
                                   const CaptureCloudOptions& opt, bool* computed = nullptr);
// Captures to clouds with the device ops made once (pipelines, tables): make one per process
// (or per season, on the robot) and run it capture after capture. The host stages of the
// captures of one Run go across every core; the device stages run as one batch.
// One Run's wall time: its host stages (across the cores) and its device stages (one batch).
struct ExtractRunTimes {
  double host_ms = 0, device_ms = 0;
};

class CaptureExtractor {
 public:
  static Result<CaptureExtractor> Create(std::shared_ptr<Context> ctx, const CaptureCloudOptions& opt = {});
  Result<std::vector<CaptureClouds>> Run(const std::vector<const Capture*>& captures,
                                         ExtractRunTimes* times = nullptr) const;
  const CaptureCloudOptions& options() const { return opt_; }

 private:
  std::shared_ptr<Context> ctx_;
  CaptureCloudOptions opt_;
  std::shared_ptr<DisparityRefiner> refiner_;  // none when refinement is off
  std::shared_ptr<CloudExtractor> extractor_;
};

// One-off: CaptureExtractor::Create(ctx, opt) then Run(captures).
Result<std::vector<CaptureClouds>> ExtractCaptures(const std::shared_ptr<Context>& ctx,
                                                   const std::vector<const Capture*>& captures,
                                                   const CaptureCloudOptions& opt = {});

}  // namespace pomona
