// Ground truth of a capture (labels.json). Every capture kind maps its detections (mask ids,
// or point-cloud instance ids for scan captures) to a fruitlet / organ id kept across days
// (-1: unknown or false detection). Synthetic captures also carry the exact state of every
// fruitlet of the cluster, visible or not, and name their exact disparity map.
#pragma once
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

// A shoulder lobe: an ellipsoid with the body's rotation, its own centre and semi-axes.
struct LobeTruth {
  cv::Point3d centre_m;
  cv::Vec3d semi_axes_m;
};

// One fruitlet's true state in this capture; positions in metres in the left camera frame
// (x right, y down, z forward). Its surface is that of the union of the body ellipsoid
//   { centre + R * diag(semi_axes) * s : |s| = 1 }
// and its lobes (the same with each lobe's centre and semi-axes).
struct FruitletTruth {
  int fruitlet_id = -1;
  cv::Point3d centre_m;
  double diameter_mm = 0;            // equatorial (caliper) diameter
  cv::Vec3d semi_axes_m;             // ellipsoid semi-axes; the third is along the stalk
  cv::Matx33d rotation = cv::Matx33d::eye();  // ellipsoid axes -> left camera frame
  bool present = true;               // false once it has fallen off (then not rendered)
  bool drops = false;                // stops growing and falls off later in the season
  int visible_pixels = 0;            // in the left image, after occlusion
  int unoccluded_pixels = 0;         // in the left image if nothing were in front of it
  bool detected = false;             // has a mask in masks.json
  std::vector<LobeTruth> lobes;
};

struct Labels {
  std::map<int, int> detection_fruitlet;      // mask / instance id -> fruitlet id (-1 unknown)
  std::vector<FruitletTruth> fruitlets;       // synthetic only: every fruitlet of the cluster
  std::string gt_disparity;                   // file name of the exact disparity, "" if none
  double growth_day = 0;                      // synthetic: days since the season's first session

  int FruitletOf(int detection_id) const;     // -1 when unknown
  const FruitletTruth* Truth(int fruitlet_id) const;
};

Result<Labels> ReadLabels(const std::string& path);
Status WriteLabels(const std::string& path, const Labels& labels);

}  // namespace pomona
