// Backproject: mask pixels + disparity -> camera-frame points, for every fruitlet of every
// image in one dispatch. Slot i of the layout holds a pixel index of its segment's image; the
// point is z = fx * B / (d + doffs), x = (u - cx) z / fx, y = (v - cy) z / fy, with w = 1, or
// w = 0 when the disparity is invalid (<= 0, non-finite), d + doffs <= 0 or z > zmax.
#pragma once
#include <memory>

#include "kernels/cloud/cloud_layout.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class Backproject {
 public:
  static Result<Backproject> Create(std::shared_ptr<Context> ctx);
  // pix: uint per slot; disp: every image's disparity at its disp_offset; pts: vec4 per slot.
  Status Record(Stream& s, const CloudLayoutBuffers& L, const Buffer& pix, const Buffer& disp, Buffer& pts) const;
  // One pixel, exactly as the shader computes it; false when dropped.
  static bool Reference(const CloudImageGpu& cam, float d, uint32_t pixel, float xyz[3]);

 private:
  Status RecordNative(Stream& s, const CloudLayoutBuffers& L, const Buffer& pix, const Buffer& disp, Buffer& pts) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t wg_ = 64, per_ = 16;
};

}  // namespace pomona
