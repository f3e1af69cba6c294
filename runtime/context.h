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

#include "runtime/result.h"

namespace pomona {

// kNative is Pomona's own CPU backend (no Vulkan: every op's native implementation on a
// thread pool); kCpu is a Vulkan CPU driver such as lavapipe.
enum class DeviceType { kDiscrete, kIntegrated, kVirtual, kCpu, kNative, kOther };
const char* ToString(DeviceType t);  // "discrete", "integrated", "virtual", "cpu", "cpu-native", "other"

// Read once per device; kernels choose tile sizes and buffer splits from it.
struct Capabilities {
  uint32_t index = 0;
  std::string name;
  DeviceType type = DeviceType::kOther;
  uint32_t vendor_id = 0, device_id = 0;
  std::string api_version;       // "1.3.230"
  std::string driver;            // driver name + info where the device reports them
  uint32_t subgroup_size = 0;    // default subgroup size; shaders never assume it
  uint32_t min_subgroup_size = 0, max_subgroup_size = 0;
  bool fp16 = false, int8 = false, storage16 = false;
  // VK_NV_cooperative_matrix with 16x16x16 fp16 products into fp32 sums at subgroup scope (and the
  // shaderFloat16 and vulkanMemoryModel its shader needs): the GEMM's coop schedule (kernels/nn/gemm.h).
  bool coop_matrix = false;
  bool bf16 = false;             // bf16 products in hardware (native: AMX-BF16 tiles or AVX512-BF16)
  uint32_t shared_memory_bytes = 0;
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_workgroup_size[3] = {0, 0, 0};
  uint32_t max_workgroup_count[3] = {0, 0, 0};
  uint64_t max_storage_buffer_range = 0;
  uint64_t min_storage_buffer_offset_alignment = 0;
  uint64_t max_texel_buffer_elements = 0;        // uniform texel buffers (KernelSpec::texel_formats)
  uint64_t min_texel_buffer_offset_alignment = 0;
  uint64_t device_local_bytes = 0;
  bool timestamps = false;
  double timestamp_period_ns = 0.0;
};

class Stream;  // runtime/stream.h

struct ContextOptions {
  // Index or case-insensitive name substring; empty means $POMONA_DEVICE, then the best device.
  std::string device;
  // Khronos validation layer with every message counted as an error; -1 reads $POMONA_VALIDATION.
  int validation = -1;
  // Test hook: pretend maxStorageBufferRange is this small (0 = the device's own), so that
  // buffer splitting is exercised without allocating hundreds of MiB.
  uint64_t storage_range_limit = 0;
  // Test hook: pretend maxTexelBufferElements is this small (0 = the device's own); below one
  // storage binding's worth of texels, ops read through storage buffers instead (texel_reads).
  uint64_t texel_element_limit = 0;
  // The discrete-GPU memory path on any device: storage buffers are never mapped and every
  // Upload/Download goes through staging buffers. -1 reads $POMONA_STAGED; discrete GPUs are
  // always staged.
  int staged = -1;
  // Threads of the native CPU backend; 0 reads $POMONA_THREADS, then the machine's cores.
  unsigned threads = 0;
  // Pick the best Vulkan device even where the native backend ranks higher (shader tests and
  // benches); an explicit device or $POMONA_DEVICE still wins.
  bool vulkan = false;
  // Launch shapes (runtime/schedule.h): 1 the GPU ones, 0 the CPU-driver ones, -1 reads
  // $POMONA_SCHEDULE (gpu|cpu), else by device type (CI runs the GPU shapes on lavapipe too).
  int gpu_schedule = -1;
  // Reduced precision on the native backend where the CPU has bf16 products (Capabilities::bf16:
  // AMX tiles, or AVX512-BF16): 1 the sparse convolutions' GEMMs take bf16 inputs with fp32 sums
  // (the shipped models' golden pairs stay within 1e-3, matches identical), 0 fp32 everywhere,
  // -1 reads $POMONA_PRECISION (bf16|fp32), else bf16 where the CPU has it.
  int bf16 = -1;
};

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
  struct Listing {
    std::vector<Capabilities> devices;
    uint32_t selected = 0;
  };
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
