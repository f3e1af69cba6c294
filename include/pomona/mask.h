// Instance masks of detected fruitlets (masks.json, COCO style): one entry per detection with
// id, bbox [x, y, w, h], segmentation {size: [h, w], counts} as COCO RLE (integer list or
// compressed string), optional score.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

struct Mask {
  int id = 0;            // unique within the capture; labels.json refers to it
  cv::Rect bbox;         // tight box of the mask pixels
  cv::Mat1b mask;        // full image size, 255 inside, 0 outside
  float score = 1.0f;    // detector confidence

  std::vector<cv::Point> Pixels() const;  // (x=u, y=v) of every pixel inside, row-major order
  int Area() const;
};

// Reads masks.json; every mask must be width x height when those are > 0.
Result<std::vector<Mask>> ReadMasks(const std::string& path, int width = 0, int height = 0);
// compressed=true writes COCO compressed strings, else integer-list counts.
Status WriteMasks(const std::string& path, const std::vector<Mask>& masks, bool compressed = true);

}  // namespace pomona
