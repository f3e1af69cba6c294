// Row softmax (or log-softmax) over the last dimension of [rows, D].
// Test and bench only: no product path uses it (the matcher normalises with dual_softmax); it
// stays as the plain row reduction the harness and the schedules are checked on.
#pragma once
#include <memory>

#include "runtime/buffer.h"
#include "runtime/kernel.h"
#include "runtime/schedule.h"
#include "runtime/stream.h"

namespace pomona {

class Softmax {
 public:
  static Result<Softmax> Create(std::shared_ptr<Context> ctx, uint32_t D, bool log = false);
  Status Record(Stream& s, BufferView x, BufferView y, uint64_t rows) const;
  static void Reference(const float* x, float* y, uint64_t rows, uint32_t D, bool log = false);

 private:
  void RecordNative(Stream& s, BufferView x, BufferView y, uint64_t rows) const;
  bool log_ = false;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  uint32_t d_ = 0, wg_ = 64;
  uint32_t row_wg_ = 0;  // GPU schedule: invocations of the workgroup per row (0: a row per invocation)
};

}  // namespace pomona
