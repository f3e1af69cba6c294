#include "kernels/nn/add.h"

#include <algorithm>
#include "runtime/schedule.h"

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
  const Launch launch = LaunchFor(*ctx, {op.wg_, op.per_});  // by device type
  op.wg_ = launch.wg, op.per_ = launch.per;
  POMONA_ASSIGN(op.kernel_, Kernel::Create(ctx, KernelSpec::For<AddPush>("add", 3, {op.wg_, op.per_})));
  return op;
}

Status Add::Record(Stream& s, BufferView a, BufferView b, BufferView out, uint64_t n) const {
  if (s.native()) {
    RecordNative(s, a, b, out, n);
    return {};
  }
  // Pieces that fit one binding (128 MiB on lavapipe) and one dispatch's group count.
  const uint64_t chunk = std::min(RowsPerBinding(*ctx_, 4), uint64_t{ctx_->caps().max_workgroup_count[0]} * wg_ * per_);
  ForEachChunk(n, chunk, [&](uint64_t i0, uint64_t len) {
    s.Dispatch(*kernel_, {a.Sub(i0 * 4, len * 4), b.Sub(i0 * 4, len * 4), out.Sub(i0 * 4, len * 4)},
               AddPush{static_cast<uint32_t>(len)}, DispatchGroups(len, wg_, per_), 1, 1, "add");
  });
  return {};
}

void Add::Reference(const float* a, const float* b, float* out, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) out[i] = a[i] + b[i];
}

}  // namespace pomona
