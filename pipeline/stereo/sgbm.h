// The disparity front end: semi-global matching restricted to a region of the left image (the
// masks' bounding box plus a margin) and to a disparity band derived from the rig and the
// working distance. The right image is shifted by the band's minimum disparity, so the matcher
// searches only [dmin, dmin + num) - e.g. 200-700 px for fruitlets 0.15-0.5 m away at
// f ~ 1740 px, B ~ 0.06 m - instead of the full range over the full image. Two matchers: census
// SGM (kernels/stereo/census_sgm.h, the default: one pass gives both views) and OpenCV's
// StereoSGBM (block costs; the right view from a second run on the mirrored pair).
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "kernels/stereo/census_sgm.h"
#include "runtime/result.h"

namespace pomona {

struct DisparityBand {
  int min_disparity = 0;
  int num_disparities = 128;  // multiple of 16
};

// Band for objects between z_near and z_far metres (a few pixels of slack on each side).
DisparityBand BandFromRig(double f, double baseline, double z_near = 0.15, double z_far = 0.5);
// Band when nothing is known about the rig: [0, round16(width / 6)).
DisparityBand DefaultBand(int width);

enum class StereoMatcher { kCensus, kOpenCv };

struct SgbmOptions {
  StereoMatcher matcher = StereoMatcher::kCensus;
  int block_size = 5;       // OpenCV's block
  int uniqueness = 10;      // percent, both matchers
  int speckle_window = 100;  // both matchers (cv::filterSpeckles on census SGM's output)
  int speckle_range = 2;
  int mode = 0;  // cv::StereoSGBM::MODE_SGBM
  // census SGM's penalties and intensity term (kernels/stereo/census_sgm.h), and a 3x3 median of
  // its left view
  uint32_t p1 = SgmParams{}.p1, p2 = SgmParams{}.p2, ad_cap = SgmParams{}.ad_cap;
  bool median = true;
};

// Left- and right-view disparities (float px, 0 = invalid), each over its region of the frame
// (left_at, right_at; 0 outside it): the full frame from MatchBand, the matcher's own regions
// from MatchBandRegion.
struct StereoViews {
  cv::Mat1f left, right;  // right empty unless asked for
  cv::Rect left_at, right_at;
};

// Rectangle r of the frame from `view`, which covers `at` of it (0 outside `at`).
cv::Mat1f ViewIn(const cv::Mat1f& view, cv::Rect at, cv::Rect r);

// Columns [x0, x0 + width) and rows `rows` of `img`, zero outside the image (a matcher's crop).
cv::Mat CropPadded(const cv::Mat& img, int x0, int width, cv::Range rows);

// The union of the masks' boxes grown by `margin`, clipped to the image; empty when no masks.
cv::Rect MaskRegion(const std::vector<cv::Rect>& boxes, int margin, cv::Size size);

// The band narrowed to what the scene at `pixels` (full-resolution left-image points, e.g. the
// masks') needs: the matcher at quarter resolution over the whole band, then the 3rd-97th
// percentile of the valid disparities there, widened by `slack` px and clipped to `band`. The
// full-resolution matcher's cost grows with the band, and a fruitlet cluster spans far less of
// it than the rig's working distance (e.g. 512 -> ~150 px). `band` unchanged when under a
// quarter of the samples are valid (too little texture to trust the estimate).
DisparityBand NarrowBand(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                         const std::vector<cv::Point>& pixels, const SgbmOptions& opt = {}, int slack = 24);

// Left-view disparity (float px, 0 = invalid or outside `roi`) of a rectified pair.
Result<cv::Mat1f> SgbmDisparity(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                const SgbmOptions& opt = {});
// Right-view disparity for the pixels the left `roi` can see (for the left-right check): the
// same matcher on the mirrored pair.
Result<cv::Mat1f> SgbmRightDisparity(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                     const SgbmOptions& opt = {});
// Census SGM on the host's CPU rows (CensusSgm::Compute): the left view inside `roi` and, with
// want_right, the right view over the columns the roi's band reaches, the roi's rows (integer px).
Result<StereoViews> CensusDisparity(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                    const SgbmOptions& opt = {}, bool want_right = true);
// The matcher `opt` names, both views (right only with want_right), full frame.
Result<StereoViews> MatchBand(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                              const SgbmOptions& opt = {}, bool want_right = true);
// The same over the regions the matcher fills (census SGM: the left view on `roi`, the right
// on the columns its band reaches; StereoSGBM: the full frame), without full-frame copies.
Result<StereoViews> MatchBandRegion(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                    const SgbmOptions& opt = {}, bool want_right = true);

}  // namespace pomona
