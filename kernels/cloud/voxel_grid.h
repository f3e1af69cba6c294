// VoxelGrid: pcl::VoxelGrid (leaf 0.5 mm) per segment, every segment of a batch at once, in
// three dispatches: bounds, hash insert, compaction.
// Indexing is PCL's exactly: inv = 1.0f / leaf (float), min_b = floor(min * inv),
// ijk = floor(p * inv) - min_b, so a point on a voxel boundary belongs to the upper voxel
// (floor) - the tie rule, tested against PCL with points placed on boundaries. A segment whose
// index range overflows int32 is passed through unchanged, as PCL does.
// Centroids are the mean of each voxel's points, accumulated as 19-bit fixed point inside the
// voxel (deterministic; within 1e-7 m of PCL's float sums). Output: each segment's voxels in
// its first slots, ordered by the first slot of each voxel; counts[segment] = voxels.
#pragma once
#include <array>
#include <memory>
#include <vector>

#include "kernels/cloud/cloud_layout.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

struct VoxelWorkspace {
  std::unique_ptr<Buffer> bmin, bmax, tkey, tacc, slot_of;
};

class VoxelGrid {
 public:
  static Result<VoxelGrid> Create(std::shared_ptr<Context> ctx, float leaf = 0.0005f);
  Result<VoxelWorkspace> MakeWorkspace(const CloudLayoutBuffers& L) const;
  // pts_in: vec4 per slot (w != 0 live); pts_out: vec4 per slot; counts: uint per segment.
  Status Record(Stream& s, const CloudLayoutBuffers& L, VoxelWorkspace& ws, const Buffer& pts_in, Buffer& pts_out,
                Buffer& counts) const;

  struct Voxel {
    uint32_t index;  // PCL's voxel index within the segment's bounds
    std::array<float, 3> centroid;
  };
  // CPU version of PCL's algorithm on the live points (w != 0) of one segment, sorted by index
  // (PCL's output order); empty `overflow` set when PCL would pass the input through.
  static std::vector<Voxel> Reference(const float* pts4, size_t n, float leaf, bool* overflow = nullptr);

 private:
  Status RecordNative(Stream& s, const CloudLayoutBuffers& L, VoxelWorkspace& ws, const Buffer& pts_in, Buffer& pts_out,
                      Buffer& counts) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> bounds_, insert_, compact_, chunk_count_, chunk_scan_, chunk_write_;
  float inv_ = 2000.f, leaf_ = 5e-4f;  // centroids multiply by leaf_ (voxel_compact.comp)
  uint32_t wg_ = 64, per_ = 16, cwg_ = 128, cper_ = 8;
};

}  // namespace pomona
