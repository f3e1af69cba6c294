// Centre: the minimum point count and the per-image centring (one workgroup per image, every
// image of a batch in one dispatch; on a GPU's schedule three dispatches: a workgroup per
// segment for its sum, an invocation per image for the offset and the layout, a workgroup per
// segment for the packing). A segment with fewer than min_points kept points has no
// cloud (it stays a detection); the image's offset is the mean of all kept points of the
// segments with a cloud, subtracted from them; they are packed from the image's first slot,
// segment after segment, with their mask id.
#pragma once
#include <array>
#include <memory>
#include <vector>

#include "kernels/cloud/cloud_layout.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class Centre {
 public:
  static Result<Centre> Create(std::shared_ptr<Context> ctx, uint32_t min_points = 50);
  // out_pts: vec4 per slot; out_inst: int per slot; seg_out: uvec4 per segment
  // (first output slot, points, has cloud, 0); image_out: vec4 per image (offset, points).
  Status Record(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& keep, const Buffer& kept,
                Buffer& out_pts, Buffer& out_inst, Buffer& seg_out, Buffer& image_out) const;

  struct ImageResult {
    std::array<double, 3> offset{0, 0, 0};
    std::vector<std::array<float, 3>> points;  // centred
    std::vector<int> instance;
    std::vector<uint8_t> has_cloud;  // per segment of the image
  };
  // Plain CPU version for one image: segments [first, first + count) of `segs`.
  static ImageResult Reference(const std::vector<CloudSegmentGpu>& segs, uint32_t first, uint32_t count,
                               const float* pts4, const uint32_t* keep, uint32_t min_points);

 private:
  Status RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& keep, const Buffer& kept,
                      Buffer& out_pts, Buffer& out_inst, Buffer& seg_out, Buffer& image_out) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_, sums_, offsets_, pack_;
  uint32_t min_points_ = 50;
  uint32_t wg_ = 128, per_ = 8;
};

}  // namespace pomona
