// Fruitlet point clouds of a batch of images on the device, in one stream and one submit:
// back-projection of every mask's pixels, voxel grid (0.5 mm), radius outlier removal
// (>= 20 neighbours within 2 mm), median distance filter (20 mm), minimum 50 points and
// per-image centring (METHOD-NOTES "Point-cloud extraction", steps 3-4).
#pragma once
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "kernels/cloud/backproject.h"
#include "kernels/cloud/centre.h"
#include "kernels/cloud/median_filter.h"
#include "kernels/cloud/radius_outlier.h"
#include "kernels/cloud/voxel_grid.h"

namespace pomona {

struct ExtractOptions {
  float leaf = 0.0005f;
  double outlier_radius = 0.002;
  int outlier_neighbours = 20;
  double median_radius = 0.02;
  uint32_t min_points = 50;
  float zmax = 1.0f;
};

struct StereoCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0, baseline = 0, doffs = 0;
};

struct ExtractImage {
  StereoCamera camera;
  cv::Mat1f disparity;                         // left view over `region` of the image, <= 0 invalid
  cv::Rect region;                             // where it lies (0 outside); empty: it is the whole image
  cv::Size image;                              // the image's size (0: the disparity's)
  std::vector<int> mask_ids;
  std::vector<std::vector<uint32_t>> pixels;   // per mask: v * width + u
};

struct FruitletCloud {
  int mask_id = 0;
  bool has_cloud = false;
  uint32_t pixels = 0, backprojected = 0, voxels = 0, after_outliers = 0, kept = 0;
  std::vector<cv::Point3f> points;  // centred (camera frame minus the image offset)
  cv::Point3d centroid, min, max;   // of `points`
};

struct ImageClouds {
  cv::Point3d offset;  // metres, camera frame: the mean of all kept points
  std::vector<FruitletCloud> fruitlets;
  size_t total_points = 0;
};

class CloudExtractor {
 public:
  static Result<CloudExtractor> Create(std::shared_ptr<Context> ctx, const ExtractOptions& options = {});
  Result<std::vector<ImageClouds>> Run(const std::vector<ExtractImage>& images,
                                       std::vector<KernelTiming>* timings = nullptr) const;

 private:
  std::shared_ptr<Context> ctx_;
  ExtractOptions opt_;
  std::shared_ptr<Backproject> bp_;
  std::shared_ptr<VoxelGrid> vg_;
  std::shared_ptr<RadiusOutlier> ro_;
  std::shared_ptr<MedianFilter> mf_;
  std::shared_ptr<Centre> ce_;
};

}  // namespace pomona
