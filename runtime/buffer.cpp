#include "runtime/buffer.h"

#include <cstdlib>
#include <cstring>
#include <numeric>

#include "runtime/stream.h"

namespace pomona {

MemoryRequest RequestFor(MemoryUse use, bool staged) {
  // Coherent staging needs no flush/invalidate; the spec guarantees such a type exists.
  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  const VkMemoryPropertyFlags local = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  switch (use) {
    case MemoryUse::kDevice:
      // Staged: never mapped, even where the type happens to be host-visible (resizable BAR).
      return staged ? MemoryRequest{local, 0, 0, false} : MemoryRequest{host, local, 0, true};
    case MemoryUse::kUpload: return {host, 0, local, true};
    case MemoryUse::kReadback: return {host, VK_MEMORY_PROPERTY_HOST_CACHED_BIT, local, true};
  }
  return {};
}

Result<std::unique_ptr<Buffer>> Buffer::Create(std::shared_ptr<Context> ctx, uint64_t bytes, MemoryUse use) {
  std::unique_ptr<Buffer> b(new Buffer());
  b->ctx_ = ctx;
  b->bytes_ = bytes;
  const uint64_t alloc = std::max<uint64_t>(bytes, 16);  // zero-sized buffers are illegal
  if (ctx->native()) {  // host memory, cache-line aligned (and for AVX-512 loads)
    if (bytes > ctx->caps().device_local_bytes)
      return Fail("a buffer of " + std::to_string(bytes) + " bytes is larger than this machine's memory (" +
                  std::to_string(ctx->caps().device_local_bytes) + " bytes): process less at once");
    b->mapped_ = std::aligned_alloc(64, (alloc + 63) / 64 * 64);
    if (!b->mapped_) return Fail("out of host memory for a buffer of " + std::to_string(bytes) + " bytes");
    return b;
  }
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = alloc;
  bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
              VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT |
              VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkDevice dev = ctx->device();
  POMONA_VK(vkCreateBuffer(dev, &bci, nullptr, &b->buffer_), "vkCreateBuffer(" + std::to_string(bytes) + " bytes)");
  VkMemoryRequirements req{};
  vkGetBufferMemoryRequirements(dev, b->buffer_, &req);

  const MemoryRequest want = RequestFor(use, ctx->staged());
  int type = ctx->FindMemoryType(req.memoryTypeBits, want.required, want.preferred, want.avoid);
  if (type < 0 && use == MemoryUse::kDevice) type = ctx->FindMemoryType(req.memoryTypeBits, 0, 0);
  if (type < 0)
    return Fail(std::string(use == MemoryUse::kDevice ? "no memory type for a storage buffer of "
                                                      : "no host-visible coherent memory for a staging buffer of ") +
                std::to_string(bytes) + " bytes");
  if (req.size > ctx->memory_heap_bytes(type))
    return Fail("a buffer of " + std::to_string(bytes) + " bytes is larger than the device's memory heap (" +
                std::to_string(ctx->memory_heap_bytes(type)) + " bytes): process less at once");
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = static_cast<uint32_t>(type);
  POMONA_VK(vkAllocateMemory(dev, &mai, nullptr, &b->memory_),
            "vkAllocateMemory(" + std::to_string(req.size) + " bytes)");
  POMONA_VK(vkBindBufferMemory(dev, b->buffer_, b->memory_, 0), "vkBindBufferMemory");

  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  if (want.map && (ctx->memory_type_flags(type) & host) == host)
    POMONA_VK(vkMapMemory(dev, b->memory_, 0, VK_WHOLE_SIZE, 0, &b->mapped_), "vkMapMemory");
  if (use != MemoryUse::kDevice && !b->mapped_) return Fail("staging buffer memory could not be mapped");
  return b;
}

Buffer::~Buffer() {
  if (!ctx_) return;
  if (ctx_->native()) {
    std::free(mapped_);
    return;
  }
  // An open upload batch may hold a copy into this buffer: run it before the memory goes.
  if (!mapped_ && ctx_->upload_batch()) (void)ctx_->FlushUploads();
  VkDevice dev = ctx_->device();
  if (mapped_) vkUnmapMemory(dev, memory_);
  if (buffer_) vkDestroyBuffer(dev, buffer_, nullptr);
  if (memory_) vkFreeMemory(dev, memory_, nullptr);
}

namespace {
// One staging buffer of at most kStagingChunk bytes carries a transfer piece by piece, so a
// tensor larger than the host-visible heap can still be moved: step(stream, staging, done, len).
template <typename Step>
Status InPieces(const std::shared_ptr<Context>& ctx, uint64_t n, MemoryUse use, Step&& step) {
  POMONA_ASSIGN(auto staging, Buffer::Create(ctx, std::min(n, Buffer::kStagingChunk), use));
  POMONA_ASSIGN(auto s, Stream::Create(ctx));
  for (uint64_t done = 0; done < n; done += Buffer::kStagingChunk) {
    if (done > 0) POMONA_TRY(s->Reset());
    POMONA_TRY(step(*s, *staging, done, std::min(n - done, Buffer::kStagingChunk)));
  }
  return {};
}

}  // namespace

Status CheckRange(uint64_t off, uint64_t n, uint64_t size) {
  if (off > size || n > size - off)
    return Fail("buffer access of " + std::to_string(n) + " bytes at offset " + std::to_string(off) +
                " overruns a buffer of " + std::to_string(size) + " bytes");
  return {};
}

Status Buffer::Upload(const void* src, uint64_t n, uint64_t offset) {
  POMONA_TRY(CheckRange(offset, n, bytes_));
  if (n == 0) return {};
  if (mapped_) {
    std::memcpy(static_cast<char*>(mapped_) + offset, src, n);
    return {};
  }
  if (Stream* batch = ctx_->upload_batch()) {  // runtime/upload_batch.h
    batch->Upload(src, n, *this, offset);
    return {};
  }
  return InPieces(ctx_, n, MemoryUse::kUpload, [&](Stream& s, Buffer& staging, uint64_t done, uint64_t len) -> Status {
    std::memcpy(staging.host(), static_cast<const char*>(src) + done, len);
    s.Copy(staging, 0, *this, offset + done, len);
    return s.Run();
  });
}

Status Buffer::Download(void* dst, uint64_t n, uint64_t offset) const {
  POMONA_TRY(CheckRange(offset, n, bytes_));
  if (n == 0) return {};
  if (mapped_) {
    std::memcpy(dst, static_cast<const char*>(mapped_) + offset, n);
    return {};
  }
  POMONA_TRY(ctx_->FlushUploads());  // what an open upload batch recorded lands first
  return InPieces(ctx_, n, MemoryUse::kReadback, [&](Stream& s, Buffer& staging, uint64_t done, uint64_t len) -> Status {
    s.Copy(*this, offset + done, staging, 0, len);
    POMONA_TRY(s.Run());
    std::memcpy(static_cast<char*>(dst) + done, staging.host(), len);
    return Status{};
  });
}


Status Buffer::Fill(uint32_t word) {
  if (mapped_) {
    auto* p = static_cast<uint32_t*>(mapped_);
    std::fill(p, p + bytes_ / 4, word);
    return {};
  }
  if (Stream* batch = ctx_->upload_batch()) {
    batch->Fill(*this, word);
    return {};
  }
  POMONA_ASSIGN(auto s, Stream::Create(ctx_));
  s->Fill(*this, word);
  return s->Run();
}

uint64_t RowsPerBinding(const Context& ctx, uint64_t row_bytes) {
  const uint64_t range = ctx.storage_range();
  const uint64_t align = std::max<uint64_t>(ctx.caps().min_storage_buffer_offset_alignment, 4);
  uint64_t rows = std::max<uint64_t>(range / std::max<uint64_t>(row_bytes, 1), 1);
  // Chunk starts are multiples of rows*row_bytes: make that a multiple of the alignment.
  const uint64_t step = align / std::gcd(align, row_bytes);
  if (rows >= step) rows -= rows % step;
  return rows;
}

}  // namespace pomona
