#include "kernels/add.h"

#include <algorithm>

namespace pomona {

namespace {
struct AddPush {
  uint32_t n;
  static constexpr const char* kFields = "n";
};
}  // namespace

Result<Add> Add::Create(std::shared_ptr<Context> ctx) {
  Add op;
  op.ctx_ = ctx;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<AddPush>("add", 3, {op.wg_, op.per_})));
  return op;
}

Status Add::Record(Stream& s, const Buffer& a, const Buffer& b, Buffer& out, uint64_t n) const {
  if (s.native()) { RecordNative(s, a, b, out, n); return {}; }
  const uint64_t per_group = uint64_t{wg_} * per_;
  const uint64_t chunk = std::min<uint64_t>(RowsPerBinding(*ctx_, 4),
                                            uint64_t{ctx_->caps().max_workgroup_count[0]} * per_group);
  for (uint64_t start = 0; start < n; start += chunk) {
    const uint64_t len = std::min(chunk, n - start);
    const uint32_t count = static_cast<uint32_t>(len);
    s.Dispatch(*kernel_, {BufferView(a, start * 4, len * 4), BufferView(b, start * 4, len * 4),
                          BufferView(out, start * 4, len * 4)},
               AddPush{count}, static_cast<uint32_t>((len + per_group - 1) / per_group), 1, 1, "add");
  }
  return {};
}

void Add::Reference(const float* a, const float* b, float* out, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) out[i] = a[i] + b[i];
}

}  // namespace pomona
