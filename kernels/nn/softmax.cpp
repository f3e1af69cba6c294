#include "kernels/nn/softmax.h"

#include <algorithm>
#include <cmath>

#include "runtime/dispatch.h"

namespace pomona {

namespace {
struct SoftmaxPush {
  uint32_t rows;
  static constexpr const char* kFields = "rows";
};
}  // namespace

Result<Softmax> Softmax::Create(std::shared_ptr<Context> ctx, uint32_t D, bool log) {
  if (D == 0) return Fail("softmax: D must be positive");
  Softmax op;
  op.ctx_ = ctx;
  op.d_ = D;
  op.log_ = log;
  op.row_wg_ = RowWorkgroup(*ctx, D);
  if (op.row_wg_) op.wg_ = op.row_wg_;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<SoftmaxPush>("softmax", 2, {op.wg_, D, log ? 1u : 0u,
                                                                                        op.row_wg_ ? 1u : 0u})));
  return op;
}

Status Softmax::Record(Stream& s, BufferView x, BufferView y, uint64_t rows) const {
  if (s.native()) { RecordNative(s, x, y, rows); return {}; }
  const uint64_t max_rows = uint64_t{ctx_->caps().max_workgroup_count[0]} * (row_wg_ ? 1 : wg_);
  ForEachRowChunk(*ctx_, rows, d_, max_rows, [&](uint64_t r0, uint64_t n) {
    const uint64_t off = r0 * d_ * 4, len = n * d_ * 4;
    const auto count = static_cast<uint32_t>(n);
    s.Dispatch(*kernel_, {BufferView(*x.buffer, x.offset + off, len), BufferView(*y.buffer, y.offset + off, len)},
               SoftmaxPush{count}, row_wg_ ? count : DispatchGroups(count, wg_), 1, 1,
               row_wg_ ? "softmax_rows" : "softmax");
  });
  return {};
}

void Softmax::Reference(const float* x, float* y, uint64_t rows, uint32_t D, bool log) {
  for (uint64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * D;
    const float m = *std::max_element(xr, xr + D);
    double s = 0;
    for (uint32_t i = 0; i < D; ++i) s += std::exp(static_cast<double>(xr[i]) - m);
    for (uint32_t i = 0; i < D; ++i)
      y[r * D + i] = log ? static_cast<float>(xr[i] - m - std::log(s))
                         : static_cast<float>(std::exp(static_cast<double>(xr[i]) - m) / s);
  }
}

}  // namespace pomona
