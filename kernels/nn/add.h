// Add: out = a + b over n floats (residual connections). Splits tensors larger than one
// storage binding may cover.
#pragma once
#include <memory>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/stream.h"

namespace pomona {

class Add {
 public:
  static Result<Add> Create(std::shared_ptr<Context> ctx);
  Status Record(Stream& s, BufferView a, BufferView b, BufferView out, uint64_t n) const;
  static void Reference(const float* a, const float* b, float* out, uint64_t n);

 private:
  void RecordNative(Stream& s, BufferView a, BufferView b, BufferView out, uint64_t n) const;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t wg_ = 64, per_ = 16;
};

}  // namespace pomona
