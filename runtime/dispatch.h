// Dispatch geometry every op shares: workgroup counts, the 2-D split of grids beyond the
// 65535-group limit of one dimension, and chunks of a tensor that fit one storage binding
// (maxStorageBufferRange: 128 MiB on lavapipe).
#pragma once
#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/buffer.h"

namespace pomona {

// Workgroups covering n elements at wg invocations x per elements (at least 1).
inline uint32_t DispatchGroups(uint64_t n, uint64_t wg, uint64_t per = 1) {
  const uint64_t g = (n + wg * per - 1) / (wg * per);
  return static_cast<uint32_t>(g ? g : 1);
}
// A dispatch of `groups` workgroups as a 2-D grid (x at most 65535); shaders flatten it
// (sp_group() in shaders/include/common.glsl) and return past the last group.
struct Grid {
  uint32_t x = 1, y = 1;
};
inline Grid SplitGroups(uint64_t groups) {
  if (groups == 0) groups = 1;
  const uint64_t x = std::min<uint64_t>(groups, 65535);
  return {static_cast<uint32_t>(x), static_cast<uint32_t>((groups + x - 1) / x)};
}
inline Grid GridFor(uint64_t n, uint64_t wg, uint64_t per = 1) { return SplitGroups(DispatchGroups(n, wg, per)); }

// Calls fn(first, count) over [0, n) in pieces of at most `chunk` (chunk >= 1).
template <typename Fn>
void ForEachChunk(uint64_t n, uint64_t chunk, Fn&& fn) {
  chunk = std::max<uint64_t>(chunk, 1);
  for (uint64_t i0 = 0; i0 < n; i0 += chunk) fn(i0, std::min(chunk, n - i0));
}
// Calls fn(first_row, row_count) for chunks of a row-major [rows, row_floats] float tensor
// that fit one binding and start aligned, at most max_rows rows each.
template <typename Fn>
void ForEachRowChunk(const Context& ctx, uint64_t rows, uint64_t row_floats, uint64_t max_rows, Fn&& fn) {
  ForEachChunk(rows, std::min(RowsPerBinding(ctx, row_floats * 4), max_rows), fn);
}

// A device buffer of at least 16 bytes holding `v` (weights, index tables, tests).
template <typename T>
Result<std::unique_ptr<Buffer>> DeviceVector(std::shared_ptr<Context> ctx, const std::vector<T>& v, uint64_t min_count = 0) {
  const uint64_t bytes = std::max<uint64_t>({16, v.size() * sizeof(T), min_count * sizeof(T)});
  POMONA_ASSIGN(auto b, Buffer::Create(std::move(ctx), bytes));
  if (!v.empty()) POMONA_TRY(b->Upload(v.data(), v.size() * sizeof(T)));
  return b;
}

}  // namespace pomona
