// LrCheck: left-right consistency of a disparity pair. A left disparity d at (x, y) is kept
// when the right disparity at xr = floor(x - d + 0.5) is valid and |d - dR| <= max_diff;
// everything else becomes 0 (invalid). Many images of one size in one dispatch.
#pragma once
#include <memory>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class LrCheck {
 public:
  static Result<LrCheck> Create(std::shared_ptr<Context> ctx);
  Status Record(Stream& s, const Buffer& left, const Buffer& right, Buffer& out, uint32_t w, uint32_t h,
                uint32_t count, float max_diff = 1.0f) const;
  static void Reference(const float* left, const float* right, float* out, int w, int h, float max_diff = 1.0f);

 private:
  Status RecordNative(Stream& s, const Buffer& left, const Buffer& right, Buffer& out, uint32_t w, uint32_t h, uint32_t count, float max_diff) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t wg_ = 64, per_ = 16;
};

}  // namespace pomona
