// The PCL half of ICP-Assoc: voxel-downsample both clouds, then ICP (coarse, then fine
// correspondence distance). It is its own shared library, libpomona_pcl, compiled for the
// instruction set libpcl was built with (baseline x86-64) and exporting only this function.
// Eigen's heap alignment follows the instruction set even with EIGEN_MAX_ALIGN_BYTES=16: 32
// bytes under AVX (its own aligned_malloc, an offset into a malloc block), 16 under SSE (plain
// malloc). Inside libpomona the linker kept one copy of each Eigen inline function for both
// kinds of unit, pairing one's aligned_malloc with the other's free (a bad free in a clang
// -O1 build; gcc -O3 inlines them and hides it). Only plain types cross this boundary.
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
