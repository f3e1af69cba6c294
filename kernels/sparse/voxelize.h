// Voxelize: points (x, y, z, batch as float) -> the unique voxels (batch, floor(p / voxel)) in
// first-occurrence order (so sorted by batch when the points are), their count in
// counts[out_slot], and the level's hash table of those voxels. All on the device: hash insert,
// ownership flags, compaction, table build (7 dispatches, one fill).
#pragma once
#include <array>

#include "kernels/sparse/unique_coords.h"

namespace pomona {

class Voxelize {
 public:
  // voxel: the voxel size as a double (its float hi + lo parts become spec constants).
  static Result<Voxelize> Create(std::shared_ptr<Context> ctx, uint64_t max_points, double voxel);
  // points: vec4 rows (x, y, z, batch), the first n used; lo: their low parts (x, y, z, 0)
  // (double = hi + lo), or null for plain float points. out: coordinates of max_points rows and
  // a table of HashCapacity(max_points) slots, filled (stride 1).
  Status Record(Stream& s, const Buffer& points, const Buffer* lo, uint32_t n, const SparseLevel& out,
                const Buffer& status) const;
  uint64_t max_points() const { return max_points_; }
  double voxel() const { return voxel_; }

  // Splits double points into the hi/lo float rows Record takes.
  static void SplitPoints(const std::vector<std::array<double, 3>>& xyz, const std::vector<int32_t>& batch,
                          std::vector<float>& hi, std::vector<float>& lo);
  // CPU reference: unique voxels (b, floor(p / voxel)) in first-occurrence order, in double.
  static std::vector<Coord> Reference(const std::vector<std::array<double, 4>>& points, double voxel);

 private:
  void RecordNative(Stream& s, const Buffer& points, const Buffer* lo, uint32_t n, Buffer& counts, uint32_t out_slot, Buffer& out_coords, Buffer& out_table, const Buffer& status) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> insert_, flag_;
  std::shared_ptr<UniqueCoords> unique_;
  uint64_t max_points_ = 0;
  double voxel_ = 0.03;
  std::shared_ptr<Buffer> zero_lo_;
  uint32_t wg_ = 64, per_ = 4;
};

}  // namespace pomona
