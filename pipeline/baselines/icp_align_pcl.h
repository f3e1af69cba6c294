// The PCL half of ICP-Assoc: voxel-downsample both clouds, then ICP (coarse, then fine
// correspondence distance). It is its own shared library, libpomona_pcl, compiled for the
// instruction set and Eigen alignment libpcl was built with and exporting only this function:
// its Eigen and PCL inline code is then never merged with libpomona's (compiled for
// x86-64-v3, 32-byte alignment), whose aligned_malloc frees differently. Only plain types cross.
#pragma once
#include <array>
#include <vector>

namespace pomona {

struct IcpAlignResult {
  std::array<float, 16> transform{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // A -> B, column-major
  bool converged = false;
};

// a_xyz, b_xyz: packed x y z; fewer than 3 points (after downsampling) on a side: identity.
__attribute__((visibility("default"))) IcpAlignResult IcpAlignPcl(const std::vector<float>& a_xyz,
                                                                  const std::vector<float>& b_xyz, float voxel_m,
                                                                  float coarse_distance_m, float fine_distance_m,
                                                                  int max_iterations);

}  // namespace pomona
