// Point clouds with a per-point instance id, as binary little-endian PLY:
//   element vertex N; property float x, y, z; property int instance.
// The reader also takes ASCII PLY and extra vertex properties (skipped); comments are kept.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

struct PlyCloud {
  std::vector<cv::Point3f> points;
  std::vector<int> instance;          // same length as points
  std::vector<std::string> comments;  // header "comment" lines, without the keyword
};

Result<PlyCloud> ReadPly(const std::string& path);
Status WritePly(const std::string& path, const PlyCloud& cloud);  // atomic

}  // namespace pomona
