#include "pipeline/apriltag.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace pomona {

std::vector<TagDetection> DetectAprilTags(const cv::Mat& image, float decimate) {
  if (image.empty()) return {};
  cv::Mat1b gray;
  if (image.channels() == 1) {
    image.convertTo(gray, CV_8U);
  } else {
    cv::Mat g;
    cv::cvtColor(image, g, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    gray = g;
  }
  return DetectTags36h11(gray, decimate);
}

std::optional<int> CaptureTagId(const cv::Mat& left) {
  // Quads found on the half-resolution image (the AprilTag library's own default), decoded at
  // full resolution: ~4x less time; full-resolution search only when that finds nothing.
  auto dets = DetectAprilTags(left, 2.0f);
  if (dets.empty()) dets = DetectAprilTags(left);
  if (dets.empty()) return std::nullopt;
  auto best = std::min_element(dets.begin(), dets.end(), [](const TagDetection& a, const TagDetection& b) {
    if (a.hamming != b.hamming) return a.hamming < b.hamming;
    return a.decision_margin > b.decision_margin;
  });
  return best->id;
}

}  // namespace pomona
