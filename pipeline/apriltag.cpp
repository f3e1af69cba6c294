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
  // Quads searched for on a decimated image and decoded at full resolution: on a 1440x1080
  // capture 1/4 takes ~22 ms, 1/2 (the library's default) ~95, full ~500; a cluster's tag spans
  // tens of pixels, so 1/4 finds it and the finer searches run only when it does not.
  std::vector<TagDetection> dets;
  for (float decimate : {4.0f, 2.0f, 1.0f})
    if (dets.empty()) dets = DetectAprilTags(left, decimate);
  if (dets.empty()) return std::nullopt;
  auto best = std::min_element(dets.begin(), dets.end(), [](const TagDetection& a, const TagDetection& b) {
    if (a.hamming != b.hamming) return a.hamming < b.hamming;
    return a.decision_margin > b.decision_margin;
  });
  return best->id;
}

}  // namespace pomona
