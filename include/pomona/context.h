// Context: one device (a Vulkan device, or the native CPU backend) and what it can do
// (Capabilities). Every op, the matcher and the tracker run on a Context; a process makes one
// and shares it. Outside the project a Context is opaque: OpenContext makes it (the device
// chosen by ContextOptions::device, else $POMONA_DEVICE, else the best one), ListDevices says
// what the machine has, CapabilitiesOf what the context's device can do.
//
//   auto ctx = pomona::OpenContext().value();
//   std::printf("%s\n", pomona::CapabilitiesOf(*ctx).name.c_str());
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pomona/status.h"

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

// Every device with its capabilities, and which one OpenContext would pick.
struct DeviceListing {
  std::vector<Capabilities> devices;
  uint32_t selected = 0;
};

// Device time of one labelled step (timestamps on Vulkan, the host clock on the native backend).
struct KernelTiming {
  std::string label;
  double ms = 0.0;
};

class Context;  // runtime/context.h inside the project

Result<std::shared_ptr<Context>> OpenContext(const ContextOptions& options = {});
Result<DeviceListing> ListDevices(const ContextOptions& options = {});
const Capabilities& CapabilitiesOf(const Context& ctx);

}  // namespace pomona
