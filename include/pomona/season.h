// What the season store (SQLite, pipeline/track/store.h inside the project) holds, as a tracker
// reads it back: a cluster, and one observation of a fruitlet in a capture.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace pomona {

struct StoredCluster {
  int64_t id = 0;
  std::string key;         // "tag N" or "cluster ID"
  std::string cluster_id;  // capture.json cluster_id of its first capture
  int tag_id = -1;
  std::string tag_source;  // detected | capture.json | cluster_id (of its first capture)
};

struct StoredObservation {
  int64_t capture = 0;
  int mask = -1;
  int64_t fruitlet = 0;                // persistent id; 0: none (a detection without a cloud)
  int number = 0;                      // the fruitlet's number within its cluster (0: none)
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // camera frame, metres
  std::optional<double> diameter_mm;
  float score = 0;                     // association score; 0 for a fruitlet seen first here
  std::string method, model;
  std::vector<Eigen::Vector3f> points;  // centred, as the association sees it (empty unless asked)
};

}  // namespace pomona
