// PCL half of ICP-Assoc (see icp_align_pcl.h for why it is a library of its own).
#include "pipeline/baselines/icp_align_pcl.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

namespace pomona {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Cloud::Ptr Downsampled(const std::vector<float>& xyz, float voxel) {
  Cloud::Ptr all(new Cloud);
  for (size_t i = 0; i + 2 < xyz.size(); i += 3) all->push_back(pcl::PointXYZ(xyz[i], xyz[i + 1], xyz[i + 2]));
  if (all->empty() || voxel <= 0) return all;
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(all);
  grid.setLeafSize(voxel, voxel, voxel);
  grid.filter(*out);
  return out;
}

}  // namespace

IcpAlignResult IcpAlignPcl(const std::vector<float>& a_xyz, const std::vector<float>& b_xyz, float voxel_m,
                           float coarse_distance_m, float fine_distance_m, int max_iterations) {
  IcpAlignResult out;
  auto src = Downsampled(a_xyz, voxel_m), dst = Downsampled(b_xyz, voxel_m);
  if (src->size() < 3 || dst->size() < 3) return out;
  Eigen::Matrix4f T = Eigen::Matrix4f::Identity();
  for (float dist : {coarse_distance_m, fine_distance_m}) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(src);
    icp.setInputTarget(dst);
    icp.setMaxCorrespondenceDistance(dist);
    icp.setMaximumIterations(max_iterations);
    icp.setTransformationEpsilon(1e-10);
    icp.setEuclideanFitnessEpsilon(1e-12);
    Cloud aligned;
    icp.align(aligned, T);
    if (icp.hasConverged()) {
      T = icp.getFinalTransformation();
      out.converged = true;
    }
  }
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) out.transform[c * 4 + r] = T(r, c);
  return out;
}

}  // namespace pomona
