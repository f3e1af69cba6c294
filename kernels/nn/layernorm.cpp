#include "kernels/nn/layernorm.h"

#include <cmath>

#include "runtime/dispatch.h"

namespace pomona {

namespace {
struct LayerNormPush {
  uint32_t rows;
  static constexpr const char* kFields = "rows";
};
}  // namespace

Result<LayerNorm> LayerNorm::Create(std::shared_ptr<Context> ctx, uint32_t D, float eps) {
  if (D == 0) return Fail("layernorm: D must be positive");
  LayerNorm op;
  op.ctx_ = ctx;
  op.d_ = D;
  op.eps_ = eps;
  op.row_wg_ = RowWorkgroup(*ctx, D);
  if (op.row_wg_) op.wg_ = op.row_wg_;
  // 1 / D from the host, on both backends alike (a device may round a division by 2.5 ulp).
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<LayerNormPush>(
                                                    "layernorm", 4, {op.wg_, D, FloatBits(eps), op.row_wg_ ? 1u : 0u,
                                                                     FloatBits(op.inv_d())})));
  return op;
}

Status LayerNorm::Record(Stream& s, BufferView x, BufferView gamma, BufferView beta, BufferView y,
                       uint64_t rows) const {
  if (s.native()) { RecordNative(s, x, gamma, beta, y, rows); return {}; }
  const uint64_t max_rows = uint64_t{ctx_->caps().max_workgroup_count[0]} * (row_wg_ ? 1 : wg_);
  ForEachRowChunk(*ctx_, rows, d_, max_rows, [&](uint64_t r0, uint64_t n) {
    const uint64_t off = r0 * d_ * 4, len = n * d_ * 4;
    const auto count = static_cast<uint32_t>(n);
    s.Dispatch(*kernel_, {BufferView(*x.buffer, x.offset + off, len), gamma, beta,
                          BufferView(*y.buffer, y.offset + off, len)},
               LayerNormPush{count}, row_wg_ ? count : DispatchGroups(count, wg_), 1, 1,
               row_wg_ ? "layernorm_rows" : "layernorm");
  });
  return {};
}

void LayerNorm::Reference(const float* x, const float* gamma, const float* beta, float* y, uint64_t rows,
                          uint32_t D, float eps) {
  for (uint64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * D;
    double mean = 0, var = 0;
    for (uint32_t i = 0; i < D; ++i) mean += xr[i];
    mean /= D;
    for (uint32_t i = 0; i < D; ++i) var += (xr[i] - mean) * (xr[i] - mean);
    const double inv = 1.0 / std::sqrt(var / D + eps);
    for (uint32_t i = 0; i < D; ++i) y[r * D + i] = static_cast<float>((xr[i] - mean) * inv * gamma[i] + beta[i]);
  }
}

}  // namespace pomona
