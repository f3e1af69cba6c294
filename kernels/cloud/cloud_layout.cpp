#include "kernels/cloud/cloud_layout.h"

#include <string>

namespace pomona {

CloudLayout CloudLayout::Build(const std::vector<uint32_t>& segs_per_image, const std::vector<uint32_t>& capacity,
                               const std::vector<uint32_t>& ids) {
  CloudLayout L;
  uint32_t seg = 0, slot = 0, table = 0;
  for (uint32_t im = 0; im < segs_per_image.size(); ++im) {
    CloudImageGpu g;
    g.first_seg = seg;
    g.seg_count = segs_per_image[im];
    g.slot_start = slot;
    for (uint32_t j = 0; j < segs_per_image[im]; ++j, ++seg) {
      CloudSegmentGpu s;
      s.start = slot;
      s.capacity = capacity[seg];
      s.image = im;
      s.id = seg < ids.size() ? ids[seg] : seg;
      uint32_t ts = 64;
      while (ts < 2u * s.capacity) ts <<= 1;
      s.table_off = table;
      s.table_size = ts;
      s.first_chunk = uint32_t(L.chunk_seg.size());
      s.chunks = (s.capacity + kCloudChunk - 1) / kCloudChunk;
      L.chunk_seg.insert(L.chunk_seg.end(), s.chunks, seg);
      table += ts;
      slot += s.capacity;
      L.seg_of.insert(L.seg_of.end(), s.capacity, seg);
      L.segs.push_back(s);
    }
    g.slot_count = slot - g.slot_start;
    L.images.push_back(g);
  }
  L.slots = slot;
  L.table_slots = table;
  if (L.seg_of.empty()) L.seg_of.push_back(0);  // keep buffers non-empty
  if (L.chunk_seg.empty()) L.chunk_seg.push_back(0);
  if (L.segs.empty()) L.segs.push_back({});
  return L;
}

Result<CloudLayoutBuffers> CloudLayoutBuffers::Upload(const std::shared_ptr<Context>& ctx, const CloudLayout& L) {
  CloudLayoutBuffers b;
  auto images = L.images;
  if (images.empty()) images.push_back({});
  POMONA_ASSIGN(b.images, Buffer::Create(ctx, images.size() * sizeof(CloudImageGpu)));
  POMONA_TRY(b.images->Upload(images.data(), images.size() * sizeof(CloudImageGpu)));
  POMONA_ASSIGN(b.segs, Buffer::Create(ctx, L.segs.size() * sizeof(CloudSegmentGpu)));
  POMONA_TRY(b.segs->Upload(L.segs.data(), L.segs.size() * sizeof(CloudSegmentGpu)));
  POMONA_ASSIGN(b.seg_of, Buffer::FromHost<uint32_t>(ctx, L.seg_of));
  POMONA_ASSIGN(b.chunk_seg, Buffer::FromHost<uint32_t>(ctx, L.chunk_seg));
  b.nimages = static_cast<uint32_t>(L.images.size());
  b.nsegs = 0;
  for (const auto& im : L.images) b.nsegs += im.seg_count;
  b.slots = L.slots;
  for (const auto& s : L.segs) b.chunks += s.chunks;
  b.table_slots = L.table_slots;
  return b;
}

Status CheckCloudRange(const Context& ctx, uint64_t slots, uint64_t bytes_per_slot, const char* who) {
  if (slots * bytes_per_slot > ctx.storage_range())
    return Fail(std::string(who) + ": " + std::to_string(slots) + " point slots of " + std::to_string(bytes_per_slot) +
                " bytes exceed one storage binding (" + std::to_string(ctx.storage_range()) +
                " bytes); split the batch into fewer images");
  return {};
}

}  // namespace pomona
