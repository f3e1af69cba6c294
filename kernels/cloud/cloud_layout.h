// The GPU layout shared by the cloud kernels (shaders/include/cloud.glsl mirrors it): a batch
// of images, each with its segments (one per fruitlet mask); segment s owns `capacity`
// consecutive slots from `start` in every per-slot array (points, flags, pixel indices), and
// a power-of-two hash table region for the voxel grid. Segments of an image are contiguous and
// images follow each other, so one dispatch covers every fruitlet of every image.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/buffer.h"

namespace pomona {

// An image's disparity travels as its rows [row_begin, row_end) only (those its masks' pixels
// lie in), packed from float disp_offset of the batch's disparity buffer; pixel px = v * width + u
// is read there iff it lies in those rows (PackedIndex).
struct CloudImageGpu {
  float fx = 0, fy = 0, cx = 0, cy = 0;
  float baseline = 0, doffs = 0, zmax = 0, pad0 = 0;
  uint32_t width = 0, row_end = 0, disp_offset = 0, row_begin = 0;
  uint32_t first_seg = 0, seg_count = 0, slot_start = 0, slot_count = 0;
};
static_assert(sizeof(CloudImageGpu) == 64);
// Where pixel px's disparity is in the batch's buffer, or false if its row is not packed.
inline bool PackedIndex(const CloudImageGpu& im, uint32_t px, uint32_t* at) {
  if (px < im.row_begin * im.width || px >= im.row_end * im.width) return false;
  *at = im.disp_offset + (px - im.row_begin * im.width);
  return true;
}

struct CloudSegmentGpu {
  uint32_t start = 0, capacity = 0, image = 0, table_off = 0;
  uint32_t table_size = 0, id = 0, first_chunk = 0, chunks = 0;  // chunks: kCloudChunk slots each
};
static_assert(sizeof(CloudSegmentGpu) == 32);

// Slots of a segment's chunk: the unit of the GPU schedules that give a segment several
// workgroups (voxel compact).
constexpr uint32_t kCloudChunk = 1024;

struct CloudLayout {
  std::vector<CloudImageGpu> images;
  std::vector<CloudSegmentGpu> segs;
  std::vector<uint32_t> seg_of;     // segment of every slot
  std::vector<uint32_t> chunk_seg;  // segment of every chunk
  uint32_t slots = 0;
  uint32_t table_slots = 0;

  // segs_per_image[i] segments for image i with the given capacities (all images' segments in
  // order) and mask ids. Camera fields of `images` are left for the caller.
  static CloudLayout Build(const std::vector<uint32_t>& segs_per_image, const std::vector<uint32_t>& capacity,
                           const std::vector<uint32_t>& ids);
};

// The layout on the device.
struct CloudLayoutBuffers {
  std::unique_ptr<Buffer> images, segs, seg_of, chunk_seg;
  uint32_t nimages = 0, nsegs = 0, slots = 0, table_slots = 0, chunks = 0;
  static Result<CloudLayoutBuffers> Upload(const std::shared_ptr<Context>& ctx, const CloudLayout& layout);
};

// Checks that per-slot arrays of `bytes_per_slot` fit one storage binding.
Status CheckCloudRange(const Context& ctx, uint64_t slots, uint64_t bytes_per_slot, const char* who);

}  // namespace pomona
