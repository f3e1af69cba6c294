// Discontinuity: the depth-discontinuity filter of METHOD-NOTES. With z = fB/d, a valid pixel
// is a discontinuity where max(dil - z, z - ero) / z > ratio (dil/ero: 3x3 grey dilation and
// erosion of z over valid in-image pixels). Because z = fB/d that is exactly
// d > (1 + ratio) * min3x3(d) or d < (1 - ratio) * max3x3(d), computed without division (so
// fB drops out). The mask is closed with a 3x3 square (pixels outside the image ignored, as
// cv::morphologyEx's default border does) and closed pixels are invalidated (0).
// One fused dispatch for many images of one size.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class Discontinuity {
 public:
  static Result<Discontinuity> Create(std::shared_ptr<Context> ctx);
  Status Record(Stream& s, const Buffer& in, Buffer& out, uint32_t w, uint32_t h, uint32_t count,
                float ratio = 0.01f) const;
  // CPU reference; `mask` (optional) receives the discontinuity mask before closing.
  static void Reference(const float* in, float* out, int w, int h, float ratio = 0.01f,
                        std::vector<uint8_t>* mask = nullptr);

 private:
  Status RecordNative(Stream& s, const Buffer& in, Buffer& out, uint32_t w, uint32_t h, uint32_t count, float ratio) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t wg_ = 64, per_ = 4;
};

}  // namespace pomona
