// RadiusOutlier: pcl::RadiusOutlierRemoval (radius 2 mm, setMinNeighborsInRadius(20)) per
// segment, all segments of a batch in one dispatch. PCL's count includes the query point
// (its k-nearest search with k = min + 1 returns the point itself), so a point is kept when
// at least `min_neighbours` OTHER points lie within the radius; the boundary is inclusive
// (squared distance <= radius^2, compared in double as PCL does). Squared distances are
// FLANN's ((dx^2 + dy^2) + dz^2) in float, so the kept set is PCL's exactly.
// Neighbours are found on a hash grid of cells slightly larger than the radius (one table per
// segment in the layout's table region), so the cost grows linearly with the points: two
// dispatches (insert, count) after one fill. The Reference is the plain all-pairs loop.
#pragma once
#include <memory>
#include <vector>

#include "kernels/cloud/cloud_layout.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

struct RadiusWorkspace {
  std::unique_ptr<Buffer> cells, next;  // 2 words per table slot; 1 per slot
};

class RadiusOutlier {
 public:
  static Result<RadiusOutlier> Create(std::shared_ptr<Context> ctx, double radius = 0.002, int min_neighbours = 20);
  Result<RadiusWorkspace> MakeWorkspace(const CloudLayoutBuffers& L) const;
  // pts: vec4 per slot, the first counts[segment] slots of each segment live; keep: uint per slot.
  Status Record(Stream& s, const CloudLayoutBuffers& L, RadiusWorkspace& ws, const Buffer& pts, const Buffer& counts,
                Buffer& keep) const;
  // The largest float whose double value is <= radius^2 (PCL compares float distances in double).
  static float Threshold(double radius);
  static std::vector<uint8_t> Reference(const float* pts4, size_t n, double radius, int min_neighbours);

 private:
  Status RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts, Buffer& keep) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> insert_, count_;
  float r2_ = 0;
  float inv_cell_ = 0;  // 1 / cell size; cells 1% larger than the radius (see the shader)
  uint32_t need_ = 21;
  uint32_t wg_ = 64, per_ = 2;
};

}  // namespace pomona
