#include "pipeline/stereo/sgbm.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace pomona {
namespace {

int RoundUp16(int v) { return std::max(16, (v + 15) / 16 * 16); }

cv::Mat Gray(const cv::Mat& m) {
  if (m.channels() == 1) return m;
  cv::Mat g;
  cv::cvtColor(m, g, m.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}


}  // namespace

cv::Mat CropPadded(const cv::Mat& img, int x0, int width, cv::Range rows) {
  cv::Mat out = cv::Mat::zeros(rows.size(), width, img.type());
  const int a = std::max(x0, 0), b = std::min(x0 + width, img.cols);
  if (b > a) img(rows, cv::Range(a, b)).copyTo(out(cv::Range::all(), cv::Range(a - x0, b - x0)));
  return out;
}

DisparityBand BandFromRig(double f, double baseline, double z_near, double z_far) {
  DisparityBand b;
  const double fb = std::abs(f * baseline);
  const int dmin = std::max(0, static_cast<int>(std::floor(fb / z_far)) - 4);
  const int dmax = static_cast<int>(std::ceil(fb / z_near)) + 4;
  b.min_disparity = dmin;
  b.num_disparities = RoundUp16(dmax - dmin);
  return b;
}

DisparityBand DefaultBand(int width) { return {0, RoundUp16(width / 6)}; }

cv::Rect MaskRegion(const std::vector<cv::Rect>& boxes, int margin, cv::Size size) {
  cv::Rect r;
  for (const auto& b : boxes) {
    if (b.area() <= 0) continue;
    r = r.area() ? (r | b) : b;
  }
  if (!r.area()) return {};
  r.x -= margin, r.y -= margin, r.width += 2 * margin, r.height += 2 * margin;
  return r & cv::Rect(cv::Point(0, 0), size);
}

Result<cv::Mat1f> SgbmDisparity(const cv::Mat& left_in, const cv::Mat& right_in, cv::Rect roi, DisparityBand band,
                                const SgbmOptions& opt) {
  if (left_in.empty() || right_in.empty()) return Fail("disparity: empty image");
  if (left_in.size() != right_in.size())
    return Fail("disparity: left and right differ in size (" + std::to_string(left_in.cols) + "x" +
                std::to_string(left_in.rows) + " vs " + std::to_string(right_in.cols) + "x" +
                std::to_string(right_in.rows) + ")");
  if (band.num_disparities <= 0 || band.num_disparities % 16 || band.min_disparity < 0)
    return Fail("disparity: the search band must have a multiple of 16 disparities and a minimum >= 0");
  const cv::Rect full(0, 0, left_in.cols, left_in.rows);
  roi &= full;
  cv::Mat1f out(left_in.size(), 0.f);
  if (roi.area() <= 0) return out;
  const cv::Mat left = Gray(left_in), right = Gray(right_in);
  const int num = band.num_disparities, dmin = band.min_disparity;
  // The matcher leaves its first `num` columns invalid: start the crop that far left of the roi.
  const int xa = roi.x - num, width = roi.width + num;
  const cv::Range rows(roi.y, roi.y + roi.height);
  cv::Mat lc = CropPadded(left, xa, width, rows), rc = CropPadded(right, xa - dmin, width, rows);
  const int cn = 1, bs = opt.block_size;
  auto sgbm = cv::StereoSGBM::create(0, num, bs, 8 * cn * bs * bs, 32 * cn * bs * bs, 0, 0, opt.uniqueness,
                                     opt.speckle_window, opt.speckle_range, opt.mode);
  cv::Mat d16;
  sgbm->compute(lc, rc, d16);
  for (int y = 0; y < roi.height; ++y) {
    const short* s = d16.ptr<short>(y);
    float* o = out.ptr<float>(roi.y + y);
    for (int x = 0; x < roi.width; ++x) {
      const short v = s[x + num];
      o[roi.x + x] = v < 0 ? 0.f : v / 16.f + float(dmin);
      if (v < 0) o[roi.x + x] = 0.f;
    }
  }
  return out;
}

DisparityBand NarrowBand(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                         const std::vector<cv::Point>& pixels, const SgbmOptions& opt, int slack) {
  constexpr int kScale = 4;
  roi &= cv::Rect(0, 0, left.cols, left.rows);
  if (roi.area() <= 0 || pixels.empty() || left.size() != right.size()) return band;
  // Only the part of the pair the roi's matches can reach: the roi and the band to its left, from
  // a multiple of kScale so that the quarter-resolution pixels stay the full frame's.
  const int dmax = band.min_disparity + band.num_disparities;
  const int x0 = std::max(0, roi.x - dmax) / kScale * kScale, y0 = roi.y / kScale * kScale;
  const cv::Rect reach(x0, y0, roi.x + roi.width - x0, roi.y + roi.height - y0);
  cv::Mat ls, rs;
  cv::resize(Gray(left(reach)), ls, cv::Size(), 1.0 / kScale, 1.0 / kScale, cv::INTER_AREA);
  cv::resize(Gray(right(reach)), rs, cv::Size(), 1.0 / kScale, 1.0 / kScale, cv::INTER_AREA);
  const cv::Rect croi((roi.x - x0) / kScale, (roi.y - y0) / kScale, (roi.width + kScale - 1) / kScale,
                      (roi.height + kScale - 1) / kScale);
  const DisparityBand cband{band.min_disparity / kScale, RoundUp16(band.num_disparities / kScale + 2)};
  SgbmOptions co = opt;
  co.block_size = 3;
  co.speckle_window = 0;  // small blobs are what a quarter-resolution fruitlet is
  auto views = MatchBand(ls, rs, croi, cband, co, false);
  if (!views.ok()) return band;
  const cv::Mat1f* coarse = &views->left;
  std::vector<float> d;
  for (const auto& p : pixels) {
    const int x = (p.x - x0) / kScale, y = (p.y - y0) / kScale;
    if (x < 0 || y < 0 || x >= coarse->cols || y >= coarse->rows) continue;
    const float v = (*coarse)(y, x);
    if (v > 0) d.push_back(v * kScale);
  }
  if (d.size() < 16 || d.size() * 4 < pixels.size()) return band;
  std::sort(d.begin(), d.end());
  const float lo = d[d.size() * 3 / 100], hi = d[d.size() - 1 - d.size() * 3 / 100];
  const int bmax = band.min_disparity + band.num_disparities;
  const int a = std::clamp(static_cast<int>(std::floor(lo)) - slack, band.min_disparity, bmax);
  const int b = std::clamp(static_cast<int>(std::ceil(hi)) + slack, a, bmax);
  DisparityBand out{a, RoundUp16(b - a)};
  if (out.min_disparity + out.num_disparities > bmax) out.min_disparity = std::max(0, bmax - out.num_disparities);
  return out.num_disparities < band.num_disparities ? out : band;
}

Result<cv::Mat1f> SgbmRightDisparity(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                     const SgbmOptions& opt) {
  const int W = left.cols;
  roi &= cv::Rect(0, 0, left.cols, left.rows);
  if (roi.area() <= 0) return cv::Mat1f(left.size(), 0.f);
  // right-view columns that the roi can match: [x0 - dmax, x1 - dmin)
  const int dmax = band.min_disparity + band.num_disparities;
  int r0 = std::max(0, roi.x - dmax), r1 = std::min(W, roi.x + roi.width - band.min_disparity);
  if (r1 <= r0) return cv::Mat1f(left.size(), 0.f);
  cv::Mat lf, rf;
  cv::flip(right, lf, 1);
  cv::flip(left, rf, 1);
  const cv::Rect froi(W - r1, roi.y, r1 - r0, roi.height);
  POMONA_ASSIGN(cv::Mat1f d, SgbmDisparity(lf, rf, froi, band, opt));
  cv::Mat1f out;
  cv::flip(d, out, 1);
  return out;
}

namespace {

// Census SGM's views over their own regions: the left on `roi`, the right on the columns the
// band reaches from it, the roi's rows.
Result<StereoViews> CensusRegions(const cv::Mat& left_in, const cv::Mat& right_in, cv::Rect roi, DisparityBand band,
                                  const SgbmOptions& opt, bool want_right) {
  if (left_in.empty() || right_in.empty()) return Fail("disparity: empty image");
  if (left_in.size() != right_in.size()) return Fail("disparity: left and right differ in size");
  if (band.num_disparities <= 0 || band.min_disparity < 0) return Fail("disparity: empty search band");
  roi &= cv::Rect(0, 0, left_in.cols, left_in.rows);
  StereoViews out;
  if (roi.area() <= 0) return out;
  const int num = band.num_disparities, dmin = band.min_disparity;
  // Census SGM's first valid column is num - 1: the crop starts that far left of the roi; the
  // window's rows above and below give the roi's edge rows their whole census. Cropped, then grey.
  const int xa = roi.x - (num - 1), width = roi.width + num - 1, reach = CensusSgm::kWindowRows;
  const cv::Range rows(std::max(roi.y - reach, 0), std::min(roi.y + roi.height + reach, left_in.rows));
  cv::Mat lc = Gray(CropPadded(left_in, xa, width, rows)), rc = Gray(CropPadded(right_in, xa - dmin, width, rows));
  if (lc.depth() != CV_8U) lc.convertTo(lc, CV_8U), rc.convertTo(rc, CV_8U);
  if (!lc.isContinuous()) lc = lc.clone();
  if (!rc.isContinuous()) rc = rc.clone();
  const SgmProblem pr{uint32_t(width), uint32_t(rows.size()), uint32_t(num), float(dmin)};
  SgmParams sp;
  sp.p1 = opt.p1, sp.p2 = opt.p2, sp.ad_cap = opt.ad_cap, sp.uniqueness = uint32_t(std::clamp(opt.uniqueness, 0, 99));
  cv::Mat1f dl(rows.size(), width), dr(rows.size(), width);
  POMONA_TRY(CensusSgm::Compute(lc.ptr<uint8_t>(), rc.ptr<uint8_t>(), dl.ptr<float>(), dr.ptr<float>(), pr, sp));
  const int y0 = roi.y - rows.start;
  cv::Mat1f l = dl(cv::Rect(num - 1, y0, roi.width, roi.height));
  if (opt.median) {  // salt-and-pepper mismatches, before the speckle filter sees them
    cv::Mat1f m;
    cv::medianBlur(l, m, 3);
    m.copyTo(l);
  }
  if (opt.speckle_window > 0) {
    // OpenCV's speckle filter on the roi, in its 1/16 px fixed point (exact: census SGM's
    // disparities are sixteenths), as StereoSGBM applies it to its own output.
    cv::Mat1s d16(l.size());
    for (int y = 0; y < l.rows; ++y)
      for (int x = 0; x < l.cols; ++x) d16(y, x) = l(y, x) > 0 ? short(std::lround((l(y, x) - dmin) * 16)) : short(-16);
    cv::filterSpeckles(d16, -16, opt.speckle_window, opt.speckle_range * 16);
    for (int y = 0; y < l.rows; ++y)
      for (int x = 0; x < l.cols; ++x)
        if (d16(y, x) < 0) l(y, x) = 0.f;
  }
  out.left = l.clone();
  out.left_at = roi;
  if (want_right) {
    // Right crop column c is the frame's xa - dmin + c.
    const int c0 = std::max(0, -(xa - dmin)), c1 = std::min(width, left_in.cols - (xa - dmin));
    if (c1 > c0) {
      out.right = dr(cv::Rect(c0, y0, c1 - c0, roi.height)).clone();
      out.right_at = cv::Rect(xa - dmin + c0, roi.y, c1 - c0, roi.height);
    }
  }
  return out;
}

// The views over the full frame of `size`.
StereoViews FullFrame(StereoViews v, cv::Size size, bool want_right) {
  const cv::Rect whole(0, 0, size.width, size.height);
  v.left = ViewIn(v.left, v.left_at, whole);
  v.left_at = whole;
  if (want_right) {
    v.right = ViewIn(v.right, v.right_at, whole);
    v.right_at = whole;
  }
  return v;
}

}  // namespace

cv::Mat1f ViewIn(const cv::Mat1f& view, cv::Rect at, cv::Rect r) {
  if (at == r && !view.empty()) return view;
  cv::Mat1f out(r.size(), 0.f);
  const cv::Rect o = at & r;
  if (o.area() > 0 && !view.empty()) view(o - at.tl()).copyTo(out(o - r.tl()));
  return out;
}

Result<StereoViews> CensusDisparity(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                    const SgbmOptions& opt, bool want_right) {
  POMONA_ASSIGN(auto v, CensusRegions(left, right, roi, band, opt, want_right));
  return FullFrame(std::move(v), left.size(), want_right);
}

Result<StereoViews> MatchBandRegion(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                                    const SgbmOptions& opt, bool want_right) {
  if (opt.matcher == StereoMatcher::kCensus) return CensusRegions(left, right, roi, band, opt, want_right);
  StereoViews v;
  const cv::Rect whole(0, 0, left.cols, left.rows);
  POMONA_ASSIGN(v.left, SgbmDisparity(left, right, roi, band, opt));
  v.left_at = whole;
  if (want_right) {
    POMONA_ASSIGN(v.right, SgbmRightDisparity(left, right, roi, band, opt));
    v.right_at = whole;
  }
  return v;
}

Result<StereoViews> MatchBand(const cv::Mat& left, const cv::Mat& right, cv::Rect roi, DisparityBand band,
                              const SgbmOptions& opt, bool want_right) {
  POMONA_ASSIGN(auto v, MatchBandRegion(left, right, roi, band, opt, want_right));
  return FullFrame(std::move(v), left.size(), want_right);
}

}  // namespace pomona
