// Launch shapes by device type for the element-wise kernels (one element, or one pixel's
// neighbourhood, per step, no shared memory): invocations per workgroup (spec constant 0) and
// elements per invocation (spec constant 1). A CPU driver (lavapipe) runs a workgroup as the
// SIMD lanes of one thread, so each op's own shape, with several elements per invocation,
// amortises the per-invocation cost; a GPU wants wide workgroups and many of them to hide
// memory latency, so it gets 256 invocations (within the device's limits) with a quarter of the
// elements each. Results do not depend on the shape: every element is computed alone.
#pragma once
#include <algorithm>
#include <cstdint>

#include "runtime/context.h"

namespace pomona {

struct Launch {
  uint32_t wg = 64;   // invocations per workgroup
  uint32_t per = 1;   // elements per invocation
};

// The most invocations a 1-D workgroup may have on this device, at most `most`.
inline uint32_t WorkgroupLimit(const Context& ctx, uint32_t most) {
  const auto& c = ctx.caps();
  if (c.max_workgroup_invocations) most = std::min(most, c.max_workgroup_invocations);
  if (c.max_workgroup_size[0]) most = std::min(most, c.max_workgroup_size[0]);
  return std::max(most, 1u);
}

inline Launch LaunchFor(const Context& ctx, Launch cpu) {
  if (!ctx.gpu_schedule()) return cpu;
  return {WorkgroupLimit(ctx, 256), std::max(1u, cpu.per / 4)};
}

// The workgroup-per-row schedule of row reductions (layernorm, softmax) on GPU-type devices: a
// power of two of invocations, about one per 4 elements of a D-long row, 32 to 256 (within the
// device's limits); 0 on CPU drivers, which take a row per invocation.
inline uint32_t RowWorkgroup(const Context& ctx, uint32_t D) {
  if (!ctx.gpu_schedule()) return 0;
  const uint32_t most = WorkgroupLimit(ctx, 256);
  uint32_t wg = 32;
  while (wg * 2 <= most && wg * 4 < D) wg *= 2;
  while (wg > most) wg /= 2;
  return std::max(wg, 1u);
}

}  // namespace pomona
