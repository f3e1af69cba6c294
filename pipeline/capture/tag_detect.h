// AprilTag (tag36h11) detection on a grey image, via the AprilTag library: how a capture's
// cluster is identified in the field, and how tests check the synthetic tags.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

namespace pomona {

struct TagDetection {
  int id = -1;
  int hamming = 0;
  float decision_margin = 0;
  cv::Point2d centre;
  cv::Point2d corners[4];
};

std::vector<TagDetection> DetectTags36h11(const cv::Mat1b& gray, float decimate = 2.0f);

// Makes `count` detectors ahead of the first detection (each builds the family's decode table,
// tens of ms): a process that answers captures one by one (the robot's tracker) pays it at start.
void WarmTagDetectors(int count);

}  // namespace pomona
