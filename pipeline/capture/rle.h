// COCO run-length encoding of binary masks: runs alternate 0/1 starting with 0, counted in
// column-major (Fortran) order over an h x w image. The compressed string form is COCO's
// (pycocotools maskApi rleToString / rleFrString); both forms are read, either is written.
#pragma once
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

constexpr uint64_t kMaxRlePixels = uint64_t(1) << 26;  // 8192 x 8192: far beyond any camera here

struct Rle {
  int height = 0;
  int width = 0;
  std::vector<uint32_t> counts;
};

Rle EncodeRle(const cv::Mat1b& mask);  // nonzero = inside
// Fails when the runs overrun (or fall short of) height*width pixels. `bbox`, when given, gets
// the tight box of the mask's pixels (cv::boundingRect's; empty for an empty mask).
Result<cv::Mat1b> DecodeRle(const Rle& rle, cv::Rect* bbox = nullptr);  // 0 / 255, image-sized
// The same over the box of its pixels only (*bbox, in image coordinates; empty: none).
Result<cv::Mat1b> DecodeRleBox(const Rle& rle, cv::Rect* bbox);
std::string RleToString(const std::vector<uint32_t>& counts);
Result<std::vector<uint32_t>> RleFromString(const std::string& s);

}  // namespace pomona
