// Context: the Vulkan instance, the chosen device, its compute queue and its capabilities.
// Made once per process by Context::Create; buffers, kernels and streams hold a shared_ptr.
#pragma once
#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "pomona/context.h"
#include "runtime/result.h"

namespace pomona {

class Stream;  // runtime/stream.h

class ThreadPool;
class Kernel;

class Context {
 public:
  // Exit code for "no usable Vulkan device": distinct from ordinary input errors (1).
  static constexpr int kNoDeviceExitCode = 2;

  static Result<std::shared_ptr<Context>> Create(const ContextOptions& options = {});
  // The name the native CPU backend goes by (POMONA_DEVICE=cpu-native picks it).
  static constexpr const char* kNativeName = "cpu-native";
  // Every physical device with its capabilities, and which one Create would pick.
  using Listing = DeviceListing;
  static Result<Listing> ListDevices(const ContextOptions& options = {});
  // Whether the Vulkan loader finds the Khronos validation layer (POMONA_VALIDATION needs it).
  static bool ValidationLayerAvailable();

  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkDevice device() const { return device_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
  const Capabilities& caps() const { return caps_; }
  // The largest range one storage-buffer binding may cover (after the test hook).
  uint64_t storage_range() const;
  // Ops may read a binding of texels this size through a uniform texel buffer: the device's
  // texel limit covers a whole storage binding (lavapipe, desktop GPUs; not devices with the
  // spec's minimum of 65536 texels, which take the ops' storage-buffer shaders).
  bool texel_reads(uint32_t texel_bytes) const {
    return !native() && caps_.max_texel_buffer_elements * texel_bytes >= storage_range();
  }
  bool validation() const { return messenger_ != VK_NULL_HANDLE; }
  // Storage buffers live in device-local memory the host never maps (see ContextOptions::staged).
  bool staged() const { return staged_; }
  // Element-wise kernels take the GPU launch shapes (see ContextOptions::gpu_schedule).
  bool gpu_schedule() const { return gpu_schedule_; }
  // Native ops with a bf16 path take it (see ContextOptions::bf16).
  bool bf16() const { return bf16_; }
  // The native CPU backend: no Vulkan objects, buffers are host memory, streams run host tasks.
  bool native() const { return pool_ != nullptr; }
  ThreadPool& pool() const { return *pool_; }

  // Memory type with all of `required`, then as many of `preferred` and as few of `avoid` as
  // possible (first such in the device's order); -1 if none.
  int FindMemoryType(uint32_t type_bits, VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred,
                     VkMemoryPropertyFlags avoid = 0) const;
  VkMemoryPropertyFlags memory_type_flags(int type) const { return memory_.memoryTypes[type].propertyFlags; }
  uint64_t memory_heap_bytes(int type) const { return memory_.memoryHeaps[memory_.memoryTypes[type].heapIndex].size; }

  // Queue submissions and host waits on them since the context was made, every stream's
  // (Buffer's own transfers included): what a batch costs in round trips to the device.
  uint64_t submits() const { return submits_.load(); }
  uint64_t host_waits() const { return host_waits_.load(); }

  // The stream staged uploads and fills are recorded into while an UploadBatch is open
  // (runtime/upload_batch.h), or null; FlushUploads runs what it holds so far.
  Stream* upload_batch() const { return upload_batch_; }
  Status FlushUploads();

  // Validation messages seen so far (warnings and errors); tests assert this stays empty.
  std::vector<std::string> validation_messages() const;
  void clear_validation_messages();

 private:
  friend class Kernel;  // its cache below
  friend class UploadBatch;
  Stream* upload_batch_ = nullptr;
  Context() = default;
  static VKAPI_ATTR VkBool32 VKAPI_CALL OnMessage(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                  VkDebugUtilsMessageTypeFlagsEXT,
                                                  const VkDebugUtilsMessengerCallbackDataEXT*,
                                                  void*);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  VkPhysicalDeviceMemoryProperties memory_{};
  Capabilities caps_;
  uint64_t range_limit_ = 0;
  bool staged_ = false;
  bool gpu_schedule_ = false;
  bool bf16_ = false;
  std::unique_ptr<ThreadPool> pool_;
  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
  // Kernel::Create's pipelines by spec: ops of one shape (a model's Linear layers) share one
  // pipeline instead of each compiling its own (lavapipe takes ~10 ms a pipeline).
  std::mutex kernels_mutex_;
  friend class Stream;  // counts its submits and waits
  std::atomic<uint64_t> submits_{0}, host_waits_{0};
  std::map<std::string, std::weak_ptr<Kernel>> kernels_;
};

// Context::FindMemoryType over any memory table (exposed so tests can feed a discrete GPU's).
int PickMemoryType(const VkPhysicalDeviceMemoryProperties& memory, uint32_t type_bits, VkMemoryPropertyFlags required,
                   VkMemoryPropertyFlags preferred, VkMemoryPropertyFlags avoid = 0);

// Shorthand for "VkResult not VK_SUCCESS -> Error naming the call".
std::string VkResultName(VkResult r);

}  // namespace pomona

#define POMONA_VK(call, what)                                                       \
  do {                                                                              \
    VkResult _vr = (call);                                                          \
    if (_vr != VK_SUCCESS)                                                          \
      return ::pomona::Fail(std::string(what) + " failed: " + ::pomona::VkResultName(_vr)); \
  } while (0)
