// The fruitlets of one capture as the association stage sees them: every detection, with
// its extracted point cloud (metres, centred per image) where it has one. Read from the PLY
// written by `pomona extract` (or a scan capture's clouds.ply).
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

struct Fruitlet {
  int id = -1;                           // mask id (or scan instance id)
  std::vector<Eigen::Vector3f> points;   // empty: a detection without a cloud
  Eigen::Vector3f Centroid() const;
};

struct ClusterCloud {
  std::string source;                    // file it came from
  std::vector<Fruitlet> fruitlets;       // sorted by id
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();  // centring offset (metres)
  int tag_id = -1;                       // -1: none detected
  size_t WithCloud() const;
};

// Reads `comment pomona offset|tag_id|detections` from the header; instances without a
// `detections` entry are taken from the points.
Result<ClusterCloud> LoadClusterCloud(const std::string& ply_path);

}  // namespace pomona
