// Compares voxel centroids found on the device (any order) with a reference list: a bijection
// with every pair within `tol` metres.
#pragma once
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "kernels/cloud/voxel_grid.h"

namespace pomona::test {

inline void ExpectSameVoxels(const float* got4, size_t n, const std::vector<VoxelGrid::Voxel>& ref, float tol) {
  ASSERT_EQ(n, ref.size());
  std::vector<int> used(ref.size(), 0);
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(got4[4 * i + 3], 1.f);
    double best = 1e30;
    size_t bj = 0;
    for (size_t j = 0; j < ref.size(); ++j) {
      const double dx = got4[4 * i] - ref[j].centroid[0], dy = got4[4 * i + 1] - ref[j].centroid[1],
                   dz = got4[4 * i + 2] - ref[j].centroid[2];
      const double d = dx * dx + dy * dy + dz * dz;
      if (d < best) best = d, bj = j;
    }
    ASSERT_LE(std::sqrt(best), tol) << "voxel " << i << " has no reference centroid";
    ASSERT_EQ(used[bj]++, 0) << "two voxels match reference voxel " << bj;
  }
}

}  // namespace pomona::test
