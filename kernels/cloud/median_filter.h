// MedianFilter: the paper's median distance filter per segment (every segment of a batch in one
// dispatch, a workgroup each; on a GPU's schedule a workgroup per segment and axis, then a
// dispatch over every point): m = per-axis median of the points still kept (numpy's
// median: the mean of the two middle values for an even count), then a point stays when its
// squared distance to m, ((dx^2 + dy^2) + dz^2) in float, is <= float(radius^2) (inclusive).
#pragma once
#include <array>
#include <memory>
#include <vector>

#include "kernels/cloud/cloud_layout.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class MedianFilter {
 public:
  static Result<MedianFilter> Create(std::shared_ptr<Context> ctx, double radius = 0.02);
  // keep_in/keep_out: uint per slot; kept: uint per segment; medians: vec4 per segment (m, count in).
  Status Record(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts, const Buffer& keep_in,
                Buffer& keep_out, Buffer& kept, Buffer& medians) const;
  // Direct CPU median (std::nth_element) and the same test.
  static std::vector<uint8_t> Reference(const float* pts4, const uint32_t* keep_in, size_t n, double radius,
                                        std::array<float, 3>* median = nullptr);

 private:
  Status RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pts, const Buffer& counts,
                      const Buffer& keep_in, Buffer& keep_out, Buffer& kept, Buffer& medians) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_, select_, apply_;
  float r2_ = 0;
  uint32_t wg_ = 128, per_ = 8;
};

}  // namespace pomona
