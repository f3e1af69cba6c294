// LayerNorm over the last dimension of [rows, D] (torch.nn.LayerNorm semantics).
#pragma once
#include <memory>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/schedule.h"
#include "runtime/stream.h"

namespace pomona {

class LayerNorm {
 public:
  static Result<LayerNorm> Create(std::shared_ptr<Context> ctx, uint32_t D, float eps = 1e-5f);
  Status Record(Stream& s, BufferView x, BufferView gamma, BufferView beta, BufferView y, uint64_t rows) const;
  static void Reference(const float* x, const float* gamma, const float* beta, float* y, uint64_t rows,
                        uint32_t D, float eps = 1e-5f);

 private:
  void RecordNative(Stream& s, BufferView x, BufferView gamma, BufferView beta, BufferView y, uint64_t rows) const;
  float eps_ = 1e-5f;
  float inv_d() const { return 1.f / float(d_); }  // the means' factor, on both backends
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t d_ = 0, wg_ = 64;
  uint32_t row_wg_ = 0;  // GPU schedule: invocations of the workgroup per row (0: a row per invocation)
};

}  // namespace pomona
