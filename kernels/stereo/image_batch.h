// The layout every stereo op takes: `count` float images of w x h stored back to back, bound
// and dispatched in runs of whole images that fit one binding and one dispatch.
#pragma once
#include <cstdint>
#include <initializer_list>

#include "runtime/buffer.h"
#include "runtime/dispatch.h"

namespace pomona {

// Is a disparity valid (> 0 and finite)? The shaders' valid_disparity (common.glsl).
inline bool ValidDisparity(float v) { return v > 0.f && v < 1e30f && v == v; }

struct ImageBatch {
  uint32_t w = 0, h = 0, count = 0;
  uint64_t plane() const { return uint64_t(w) * h; }
  // Images [i0, i0 + n) of a buffer holding the batch.
  BufferView Images(const Buffer& b, uint64_t i0, uint64_t n) const { return BufferView(b, i0 * plane() * 4, n * plane() * 4); }
};

// Fails "<op>: buffers smaller than ..." unless every buffer holds the whole batch.
Status CheckImageBuffers(const char* op, const ImageBatch& batch, std::initializer_list<const Buffer*> buffers);

// Calls fn(first_image, images) for runs of whole images one dispatch may take (one binding's
// range and the group-count limit at per_group pixels a workgroup); fails if not even one fits.
template <typename Fn>
Status ForEachImageRun(const Context& ctx, const char* op, const ImageBatch& batch, uint64_t per_group, Fn&& fn) {
  const uint64_t plane = batch.plane();
  const uint64_t imgs = std::min<uint64_t>(std::max<uint64_t>(1, RowsPerBinding(ctx, plane * 4)),
                                           uint64_t(ctx.caps().max_workgroup_count[0]) * per_group / plane);
  if (imgs == 0) return Fail(std::string(op) + ": one image exceeds a dispatch");
  ForEachChunk(batch.count, imgs, fn);
  return {};
}

}  // namespace pomona
