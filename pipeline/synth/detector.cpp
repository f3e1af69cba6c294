#include "pipeline/synth/detector.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "pipeline/synth/scene.h"

namespace pomona::synth {

Detections SimulateDetector(const cv::Mat1b& object, const std::vector<int>& unoccluded, const SynthParams& p, Rng& rng) {
  const int n = static_cast<int>(unoccluded.size());
  Detections out;
  out.detected.assign(n, false);
  out.visible.assign(n, 0);
  std::vector<cv::Rect> box(n);
  std::vector<int> x0(n, object.cols), y0(n, object.rows), x1(n, -1), y1(n, -1);
  for (int y = 0; y < object.rows; ++y) {
    const uint8_t* row = object.ptr<uint8_t>(y);
    for (int x = 0; x < object.cols; ++x) {
      const int k = row[x] - kFruitletBase;
      if (k < 0 || k >= n) continue;
      ++out.visible[k];
      x0[k] = std::min(x0[k], x), x1[k] = std::max(x1[k], x), y0[k] = std::min(y0[k], y), y1[k] = std::max(y1[k], y);
    }
  }
  std::vector<std::pair<Mask, int>> found;  // mask, fruitlet
  for (int k = 0; k < n; ++k) {
    const int vis = out.visible[k];
    const double frac = unoccluded[k] > 0 ? static_cast<double>(vis) / unoccluded[k] : 0;
    // Draw every random number whatever the outcome, so one fruitlet's fate doesn't shift
    // the stream for the next.
    const double u = rng.Uniform();
    const int grow = rng.Int(-p.mask_erode_max_px, p.mask_dilate_max_px);
    if (vis < p.min_mask_pixels) continue;
    const double m = p.miss_visible_fraction;
    const double p_det = (1 - p.miss_prob) * std::clamp((frac - 0.5 * m) / std::max(1e-9, m), 0.0, 1.0);
    if (u >= p_det) continue;
    const int pad = std::max(0, grow) + 1;
    cv::Rect roi = cv::Rect(x0[k] - pad, y0[k] - pad, x1[k] - x0[k] + 1 + 2 * pad, y1[k] - y0[k] + 1 + 2 * pad) &
                   cv::Rect(0, 0, object.cols, object.rows);
    cv::Mat1b local = object(roi) == (kFruitletBase + k);
    if (grow != 0) {
      const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * std::abs(grow) + 1, 2 * std::abs(grow) + 1));
      if (grow > 0) cv::dilate(local, local, kernel);
      else cv::erode(local, local, kernel);
    }
    if (cv::countNonZero(local) < p.min_mask_pixels / 2) continue;
    cv::Mat1b full = cv::Mat1b::zeros(object.rows, object.cols);
    local.copyTo(full(roi));
    Mask mk = Mask::FromFullFrame(0, full, static_cast<float>(std::clamp(0.75 + 0.25 * frac + rng.Normal(0, 0.03), 0.5, 0.999)));
    out.detected[k] = true;
    found.push_back({std::move(mk), k});
  }
  // A rare false detection: a fruitlet-sized blob on a leaf, the bud or the branch.
  if (rng.Bernoulli(p.false_detection_prob)) {
    for (int tries = 0; tries < 300; ++tries) {
      const int x = rng.Int(object.cols / 6, object.cols * 5 / 6), y = rng.Int(object.rows / 6, object.rows * 5 / 6);
      const uint8_t kind = object(y, x);
      if (kind != kLeaf && kind != kBud && kind != kBranch) continue;
      const int r = rng.Int(12, 32);
      cv::Mat1b full = cv::Mat1b::zeros(object.rows, object.cols);
      cv::ellipse(full, cv::Point(x, y), cv::Size(r, static_cast<int>(r * rng.Uniform(0.7, 1.0))), rng.Uniform(0, 180), 0, 360,
                  cv::Scalar(255), cv::FILLED);
      full &= (object == kind);
      if (cv::countNonZero(full) < p.min_mask_pixels) continue;
      Mask mk = Mask::FromFullFrame(0, full, static_cast<float>(rng.Uniform(0.5, 0.8)));
      found.push_back({std::move(mk), -1});
      break;
    }
  }
  // Mask ids in random order, so the id says nothing about which fruitlet it is.
  for (int i = static_cast<int>(found.size()) - 1; i > 0; --i) std::swap(found[i], found[rng.Int(0, i)]);
  for (size_t i = 0; i < found.size(); ++i) {
    found[i].first.id = static_cast<int>(i) + 1;
    out.mask_fruitlet[found[i].first.id] = found[i].second;
    out.masks.push_back(std::move(found[i].first));
  }
  return out;
}

}  // namespace pomona::synth
