// Instance masks of detected fruitlets (masks.json, COCO style): one entry per detection with
// id, bbox [x, y, w, h], segmentation {size: [h, w], counts} as COCO RLE (integer list or
// compressed string), optional score.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

// A mask keeps only its box: pixel (x, y) of the image is mask(y - bbox.y, x - bbox.x) inside
// the box and outside the mask beyond it (a detection covers a few thousand pixels of a
// 1.5-megapixel image).
struct Mask {
  int id = 0;            // unique within the capture; labels.json refers to it
  cv::Rect bbox;         // tight box of the mask pixels, in image coordinates (empty: no pixel)
  cv::Mat1b mask;        // bbox.size(): 255 inside, 0 outside
  cv::Size image;        // the image it is a mask of (masks.json's RLE size)
  float score = 1.0f;    // detector confidence

  std::vector<cv::Point> Pixels() const;  // (x=u, y=v) of every pixel inside, row-major order
  int Area() const;
  cv::Mat1b FullFrame() const;            // image-sized: 255 inside, 0 outside
  bool BoxInImage() const;                // bbox inside `image`, mask the box's size
  // From an image-sized mask (nonzero inside): its tight box and the box's pixels.
  static Mask FromFullFrame(int id, const cv::Mat1b& full, float score = 1.0f);
};

// Reads masks.json; every mask must be width x height when those are > 0.
Result<std::vector<Mask>> ReadMasks(const std::string& path, int width = 0, int height = 0);
// compressed=true writes COCO compressed strings, else integer-list counts.
Status WriteMasks(const std::string& path, const std::vector<Mask>& masks, bool compressed = true);

}  // namespace pomona
