// Buffer: one storage buffer and its memory. Host-visible where the device shares memory with
// the host (lavapipe, integrated GPUs); device-local with staged copies on discrete GPUs, and
// on any device whose context was made with ContextOptions::staged (tests run CI that way).
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "runtime/context.h"

namespace pomona {

// What a buffer is for decides its memory type. kDevice: storage for kernels (device-local;
// mapped only where the context shares memory with the host). kUpload / kReadback: staging for
// Upload / Download, always mapped: host-visible and coherent, away from device-local memory
// where the device offers that, and host-cached for readback where offered.
enum class MemoryUse { kDevice, kUpload, kReadback };
// The memory-type request behind a use (Context::FindMemoryType's arguments), and whether the
// buffer is mapped. Exposed so tests can check it against a discrete GPU's memory table.
struct MemoryRequest {
  VkMemoryPropertyFlags required = 0, preferred = 0, avoid = 0;
  bool map = false;
};
MemoryRequest RequestFor(MemoryUse use, bool staged);

class Buffer {
 public:
  static Result<std::unique_ptr<Buffer>> Create(std::shared_ptr<Context> ctx, uint64_t bytes,
                                                MemoryUse use = MemoryUse::kDevice);
  // Convenience: a buffer holding `data`.
  template <typename T>
  static Result<std::unique_ptr<Buffer>> FromHost(std::shared_ptr<Context> ctx, std::span<const T> data) {
    POMONA_ASSIGN(auto b, Create(std::move(ctx), data.size_bytes()));
    POMONA_TRY(b->Upload(data.data(), data.size_bytes()));
    return b;
  }
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  uint64_t bytes() const { return bytes_; }
  bool mapped() const { return mapped_ != nullptr; }
  // Host address of the contents: always on the native CPU backend, where mapped elsewhere.
  void* host() const { return mapped_; }
  Context& context() const { return *ctx_; }

  Status Upload(const void* src, uint64_t bytes, uint64_t offset = 0);
  Status Download(void* dst, uint64_t bytes, uint64_t offset = 0) const;
  template <typename T>
  Status Upload(std::span<const T> v, uint64_t offset = 0) { return Upload(v.data(), v.size_bytes(), offset); }
  template <typename T>
  Status Upload(const std::vector<T>& v, uint64_t offset = 0) { return Upload(v.data(), v.size() * sizeof(T), offset); }
  template <typename T>
  Result<std::vector<T>> Read(uint64_t count, uint64_t offset = 0) const {
    std::vector<T> v(count);
    POMONA_TRY(Download(v.data(), count * sizeof(T), offset));
    return v;
  }
  // Fill every byte with a pattern (tests poison outputs so unwritten elements show).
  Status Fill(uint32_t word);

  // Largest staging buffer one Upload/Download allocates; larger transfers go in pieces.
  static constexpr uint64_t kStagingChunk = 64ull << 20;

 private:
  Buffer() = default;
  std::shared_ptr<Context> ctx_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  uint64_t bytes_ = 0;
  void* mapped_ = nullptr;
};

// `n` bytes at `off` inside a buffer of `size` bytes, or a one-line error saying how they overrun it.
Status CheckRange(uint64_t off, uint64_t n, uint64_t size);

// A sub-range of a buffer bound to one descriptor. Offsets must respect the device's
// minStorageBufferOffsetAlignment and ranges its maxStorageBufferRange (see Split below).
struct BufferView {
  const Buffer* buffer = nullptr;
  uint64_t offset = 0;
  uint64_t range = VK_WHOLE_SIZE;
  BufferView() = default;
  BufferView(const Buffer& b) : buffer(&b), offset(0), range(b.bytes()) {}  // NOLINT: implicit by design
  BufferView(const Buffer& b, uint64_t off, uint64_t r) : buffer(&b), offset(off), range(r) {}
  // Bytes [off, off + bytes) of this view.
  BufferView Sub(uint64_t off, uint64_t bytes) const { return BufferView(*buffer, offset + off, bytes); }
};

// Typed host pointer into a view (native CPU backend: every buffer is host memory).
template <typename T>
T* HostPtr(const BufferView& v) {
  return reinterpret_cast<T*>(static_cast<char*>(v.buffer->host()) + v.offset);
}

// How many rows of `row_bytes` fit one binding, rounded down so that every chunk's start
// offset is aligned. Kernels loop over chunks of this many rows when a tensor is larger than
// one binding may cover (128 MiB on lavapipe).
uint64_t RowsPerBinding(const Context& ctx, uint64_t row_bytes);

}  // namespace pomona
