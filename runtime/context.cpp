#include "runtime/context.h"
#include "runtime/validation_count.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <atomic>
#include <cstring>
#include <thread>

#include <unistd.h>

#include "runtime/cpu_features.h"
#include "runtime/thread_pool.h"

namespace pomona {

const char* ToString(DeviceType t) {
  switch (t) {
    case DeviceType::kDiscrete: return "discrete";
    case DeviceType::kIntegrated: return "integrated";
    case DeviceType::kVirtual: return "virtual";
    case DeviceType::kCpu: return "cpu";
    case DeviceType::kNative: return "cpu-native";
    default: return "other";
  }
}

std::string VkResultName(VkResult r) {
  switch (r) {
#define C(x) case x: return #x;
    C(VK_NOT_READY) C(VK_TIMEOUT) C(VK_INCOMPLETE) C(VK_ERROR_OUT_OF_HOST_MEMORY)
    C(VK_ERROR_OUT_OF_DEVICE_MEMORY) C(VK_ERROR_INITIALIZATION_FAILED) C(VK_ERROR_DEVICE_LOST)
    C(VK_ERROR_MEMORY_MAP_FAILED) C(VK_ERROR_LAYER_NOT_PRESENT) C(VK_ERROR_EXTENSION_NOT_PRESENT)
    C(VK_ERROR_FEATURE_NOT_PRESENT) C(VK_ERROR_INCOMPATIBLE_DRIVER) C(VK_ERROR_TOO_MANY_OBJECTS)
    C(VK_ERROR_FORMAT_NOT_SUPPORTED) C(VK_ERROR_FRAGMENTED_POOL) C(VK_ERROR_OUT_OF_POOL_MEMORY)
    C(VK_ERROR_VALIDATION_FAILED_EXT)
#undef C
    default: return "VkResult " + std::to_string(static_cast<int>(r));
  }
}

namespace {

const char* kNoDriverHint =
    "no Vulkan device found: install a Vulkan driver (on Debian/Ubuntu without a GPU: "
    "apt-get install mesa-vulkan-drivers, which provides lavapipe)";

std::string Lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool EnvFlag(const char* name) {
  const char* v = std::getenv(name);
  return v && *v && std::strcmp(v, "0") != 0 && Lower(v) != "false";
}

DeviceType TypeOf(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return DeviceType::kDiscrete;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return DeviceType::kIntegrated;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return DeviceType::kVirtual;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return DeviceType::kCpu;
    default: return DeviceType::kOther;
  }
}

// Higher is better: a GPU (discrete, integrated, virtual), then the native CPU backend, then a
// Vulkan CPU driver (lavapipe: one thread, scalarised gathers, a correctness device).
int Preference(DeviceType t) {
  switch (t) {
    case DeviceType::kDiscrete: return 5;
    case DeviceType::kIntegrated: return 4;
    case DeviceType::kVirtual: return 3;
    case DeviceType::kNative: return 2;
    case DeviceType::kCpu: return 1;
    default: return 0;
  }
}

unsigned NativeThreads(unsigned wanted) {
  if (wanted) return wanted;
  if (const char* e = std::getenv("POMONA_THREADS")) {
    const long v = std::strtol(e, nullptr, 10);
    if (v > 0) return static_cast<unsigned>(v);
  }
  return std::max(1u, std::thread::hardware_concurrency());
}

Capabilities NativeCapabilities(uint32_t index, unsigned threads) {
  Capabilities c;
  c.index = index;
  c.name = std::string(Context::kNativeName) + " (" + std::to_string(threads) + " threads)";
  c.type = DeviceType::kNative;
  c.api_version = "-";
  c.driver = "pomona native CPU backend";
  c.subgroup_size = c.min_subgroup_size = c.max_subgroup_size = 1;
  c.fp16 = c.int8 = c.storage16 = false;
  c.bf16 = BestBf16Isa() != Bf16Isa::kNone;
  c.max_workgroup_invocations = 1u << 30;
  for (int i = 0; i < 3; ++i) c.max_workgroup_size[i] = c.max_workgroup_count[i] = 0xFFFFFFFFu;
  c.max_storage_buffer_range = uint64_t{1} << 62;  // host memory: no binding limit
  c.min_storage_buffer_offset_alignment = 4;
  c.max_texel_buffer_elements = uint64_t{1} << 62;
  c.min_texel_buffer_offset_alignment = 4;
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  c.device_local_bytes = pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) : 0;
  c.timestamps = true;  // host clock per task
  c.timestamp_period_ns = 1.0;
  return c;
}

std::string VersionString(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) +
         "." + std::to_string(VK_API_VERSION_PATCH(v));
}

int ComputeQueueFamily(VkPhysicalDevice pd) {
  uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> fams(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, fams.data());
  int best = -1;
  for (uint32_t i = 0; i < n; ++i) {
    if (!(fams[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    // Prefer a compute family with timestamps; the first found otherwise.
    if (best < 0 || (fams[best].timestampValidBits == 0 && fams[i].timestampValidBits > 0))
      best = static_cast<int>(i);
  }
  return best;
}

bool HasDeviceExtension(VkPhysicalDevice pd, const char* name) {
  uint32_t n = 0;
  if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> e(n);
  if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, e.data()) != VK_SUCCESS) return false;
  for (const auto& x : e)
    if (std::strcmp(x.extensionName, name) == 0) return true;
  return false;
}

// VK_NV_cooperative_matrix lists 16x16x16 products of fp16 A and B into fp32 C and D at subgroup
// scope: the shape shaders/nn/gemm_coop.comp uses.
bool HasCoopMatrix16(VkInstance inst, VkPhysicalDevice pd) {
  auto get = reinterpret_cast<PFN_vkGetPhysicalDeviceCooperativeMatrixPropertiesNV>(
      vkGetInstanceProcAddr(inst, "vkGetPhysicalDeviceCooperativeMatrixPropertiesNV"));
  if (!get) return false;
  uint32_t n = 0;
  if (get(pd, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkCooperativeMatrixPropertiesNV> props(n, {VK_STRUCTURE_TYPE_COOPERATIVE_MATRIX_PROPERTIES_NV});
  if (get(pd, &n, props.data()) != VK_SUCCESS) return false;
  for (const auto& q : props)
    if (q.MSize == 16 && q.NSize == 16 && q.KSize == 16 && q.AType == VK_COMPONENT_TYPE_FLOAT16_NV &&
        q.BType == VK_COMPONENT_TYPE_FLOAT16_NV && q.CType == VK_COMPONENT_TYPE_FLOAT32_NV &&
        q.DType == VK_COMPONENT_TYPE_FLOAT32_NV && q.scope == VK_SCOPE_SUBGROUP_NV)
      return true;
  return false;
}

Capabilities ReadCapabilities(VkInstance inst, VkPhysicalDevice pd, uint32_t index) {
  Capabilities c;
  c.index = index;
  VkPhysicalDeviceProperties base{};
  vkGetPhysicalDeviceProperties(pd, &base);
  const bool v12 = base.apiVersion >= VK_API_VERSION_1_2;
  const bool v13 = base.apiVersion >= VK_API_VERSION_1_3;

  VkPhysicalDeviceSubgroupProperties sub{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlProperties ssc{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES};
  VkPhysicalDeviceDriverProperties drv{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sub;
  if (v12) sub.pNext = &drv;
  if (v13) drv.pNext = &ssc;
  vkGetPhysicalDeviceProperties2(pd, &p2);

  c.name = base.deviceName;
  c.type = TypeOf(base.deviceType);
  c.vendor_id = base.vendorID;
  c.device_id = base.deviceID;
  c.api_version = VersionString(base.apiVersion);
  if (v12) c.driver = std::string(drv.driverName) + " " + drv.driverInfo;
  c.subgroup_size = sub.subgroupSize;
  c.min_subgroup_size = v13 ? ssc.minSubgroupSize : sub.subgroupSize;
  c.max_subgroup_size = v13 ? ssc.maxSubgroupSize : sub.subgroupSize;
  const auto& L = base.limits;
  c.shared_memory_bytes = L.maxComputeSharedMemorySize;
  c.max_workgroup_invocations = L.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    c.max_workgroup_size[i] = L.maxComputeWorkGroupSize[i];
    c.max_workgroup_count[i] = L.maxComputeWorkGroupCount[i];
  }
  c.max_storage_buffer_range = L.maxStorageBufferRange;
  c.min_storage_buffer_offset_alignment = L.minStorageBufferOffsetAlignment;
  c.max_texel_buffer_elements = L.maxTexelBufferElements;
  c.min_texel_buffer_offset_alignment = L.minTexelBufferOffsetAlignment;
  c.timestamp_period_ns = L.timestampPeriod;
  int fam = ComputeQueueFamily(pd);
  if (fam >= 0) {
    uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
    std::vector<VkQueueFamilyProperties> fams(n);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, fams.data());
    c.timestamps = fams[fam].timestampValidBits > 0 && L.timestampPeriod > 0;
  }

  if (v12) {
    VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
    VkPhysicalDeviceVulkan11Features f11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
    f12.pNext = &f11;
    VkPhysicalDeviceCooperativeMatrixFeaturesNV coop{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_NV};
    const bool coop_ext = HasDeviceExtension(pd, VK_NV_COOPERATIVE_MATRIX_EXTENSION_NAME);
    if (coop_ext) f11.pNext = &coop;
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    f2.pNext = &f12;
    vkGetPhysicalDeviceFeatures2(pd, &f2);
    c.fp16 = f12.shaderFloat16;
    c.int8 = f12.shaderInt8;
    c.storage16 = f11.storageBuffer16BitAccess;
    c.coop_matrix = coop_ext && coop.cooperativeMatrix && f12.shaderFloat16 && f12.vulkanMemoryModel &&
                    HasCoopMatrix16(inst, pd);
  }
  VkPhysicalDeviceMemoryProperties mem{};
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  for (uint32_t i = 0; i < mem.memoryHeapCount; ++i)
    if (mem.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      c.device_local_bytes = std::max<uint64_t>(c.device_local_bytes, mem.memoryHeaps[i].size);
  return c;
}

bool LayerAvailable(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

struct InstanceBundle {
  VkInstance instance = VK_NULL_HANDLE;
  std::vector<VkPhysicalDevice> devices;
};

Result<InstanceBundle> MakeInstance(bool validation, const VkDebugUtilsMessengerCreateInfoEXT* dbg) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "pomona";
  app.pEngineName = "pomona";
  uint32_t loader = VK_API_VERSION_1_0;
  vkEnumerateInstanceVersion(&loader);
  app.apiVersion = loader >= VK_API_VERSION_1_2 ? VK_API_VERSION_1_2 : VK_API_VERSION_1_1;

  std::vector<const char*> layers, exts;
  if (validation) {
    const char* layer = "VK_LAYER_KHRONOS_validation";
    if (!LayerAvailable(layer))
      return Fail(
          "POMONA_VALIDATION is set but the Khronos validation layer is not installed "
          "(apt-get install vulkan-validationlayers)");
    layers.push_back(layer);
    exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pApplicationInfo = &app;
  ici.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ici.ppEnabledLayerNames = layers.data();
  ici.enabledExtensionCount = static_cast<uint32_t>(exts.size());
  ici.ppEnabledExtensionNames = exts.data();
  // Synchronization validation always (lavapipe runs dispatches in order on one thread, so a
  // missing barrier shows only here); GPU-assisted validation (out-of-bounds shader accesses)
  // when $POMONA_GPU_AV is set: it instruments every shader and is several times slower.
  std::vector<VkValidationFeatureEnableEXT> features = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  if (EnvFlag("POMONA_GPU_AV")) features.push_back(VK_VALIDATION_FEATURE_ENABLE_GPU_ASSISTED_EXT);
  VkValidationFeaturesEXT vf{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  vf.enabledValidationFeatureCount = static_cast<uint32_t>(features.size());
  vf.pEnabledValidationFeatures = features.data();
  if (validation) {
    vf.pNext = dbg;  // also catches messages from instance creation itself
    ici.pNext = &vf;
  }

  InstanceBundle b;
  VkResult r = vkCreateInstance(&ici, nullptr, &b.instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED) return Fail(kNoDriverHint, ErrorCode::kNoDevice);
  POMONA_VK(r, "vkCreateInstance");
  uint32_t n = 0;
  vkEnumeratePhysicalDevices(b.instance, &n, nullptr);
  b.devices.resize(n);
  if (n) vkEnumeratePhysicalDevices(b.instance, &n, b.devices.data());
  // Keep only devices with a compute queue.
  std::erase_if(b.devices, [](VkPhysicalDevice pd) { return ComputeQueueFamily(pd) < 0; });
  if (b.devices.empty()) {
    vkDestroyInstance(b.instance, nullptr);
    return Fail(kNoDriverHint, ErrorCode::kNoDevice);
  }
  return b;
}

Result<uint32_t> Select(const std::vector<Capabilities>& caps, const std::string& want, bool vulkan_only) {
  if (!want.empty()) {
    bool numeric = std::all_of(want.begin(), want.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    if (numeric) {
      unsigned long i = std::stoul(want);
      if (i >= caps.size())
        return Fail("POMONA_DEVICE=" + want + ": there are only " + std::to_string(caps.size()) +
                    " Vulkan devices (see `pomona devices`)", ErrorCode::kNoDevice);
      return static_cast<uint32_t>(i);
    }
    for (const auto& c : caps)
      if (Lower(c.name).find(Lower(want)) != std::string::npos) return c.index;
    if (caps.size() == 1)  // only the native CPU backend: there is no Vulkan driver at all
      return Fail(std::string(kNoDriverHint) + "; POMONA_DEVICE=" + want + " asks for one", ErrorCode::kNoDevice);
    return Fail("POMONA_DEVICE=" + want + ": no device's name contains it (see `pomona devices`)", ErrorCode::kNoDevice);
  }
  auto rank = [&](const Capabilities& c) {
    return vulkan_only && c.type == DeviceType::kNative ? -1 : Preference(c.type);
  };
  uint32_t best = 0;
  for (const auto& c : caps)
    if (rank(c) > rank(caps[best])) best = c.index;
  return best;
}

std::string WantedDevice(const ContextOptions& o) {
  if (!o.device.empty()) return o.device;
  const char* env = std::getenv("POMONA_DEVICE");
  return env ? env : "";
}

}  // namespace

namespace {
std::atomic<uint64_t> g_validation_messages{0};
}  // namespace

uint64_t ProcessValidationMessages() { return g_validation_messages.load(); }

VKAPI_ATTR VkBool32 VKAPI_CALL Context::OnMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                  VkDebugUtilsMessageTypeFlagsEXT,
                                                  const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                  void* user) {
  if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
  std::string msg = data && data->pMessage ? data->pMessage : "(no message)";
  std::fprintf(stderr, "pomona: Vulkan validation: %s\n", msg.c_str());
  g_validation_messages.fetch_add(1);
  if (auto* self = static_cast<Context*>(user)) {
    std::lock_guard<std::mutex> lock(self->messages_mutex_);
    self->messages_.push_back(std::move(msg));
  }
  return VK_FALSE;
}

bool Context::ValidationLayerAvailable() { return LayerAvailable("VK_LAYER_KHRONOS_validation"); }

Result<Context::Listing> Context::ListDevices(const ContextOptions& options) {
  Listing out;
  auto b = MakeInstance(false, nullptr);
  if (!b.ok() && b.error() != kNoDriverHint) return b.error_info();
  if (b.ok()) {
    for (uint32_t i = 0; i < b->devices.size(); ++i) out.devices.push_back(ReadCapabilities(b->instance, b->devices[i], i));
    vkDestroyInstance(b->instance, nullptr);
  }
  out.devices.push_back(NativeCapabilities(uint32_t(out.devices.size()), NativeThreads(options.threads)));
  POMONA_ASSIGN(out.selected, Select(out.devices, WantedDevice(options), options.vulkan));
  return out;
}

Result<std::shared_ptr<Context>> Context::Create(const ContextOptions& options) {
  std::shared_ptr<Context> ctx(new Context());
  const bool validation = options.validation < 0 ? EnvFlag("POMONA_VALIDATION") : options.validation > 0;

  VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dbg.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  dbg.pfnUserCallback = &Context::OnMessage;
  dbg.pUserData = ctx.get();

  // The native CPU backend needs no Vulkan at all: decide on it before making an instance, and
  // when it is asked for by name, without even listing the Vulkan devices (no driver is loaded).
  Listing listing;
  if (!options.vulkan && Lower(WantedDevice(options)).rfind(Lower(kNativeName), 0) == 0) {
    listing.devices.push_back(NativeCapabilities(0, NativeThreads(options.threads)));
  } else {
    POMONA_ASSIGN(listing, ListDevices(options));
  }
  if (listing.devices[listing.selected].type == DeviceType::kNative) {
    ctx->caps_ = listing.devices[listing.selected];
    ctx->range_limit_ = options.storage_range_limit;
    ctx->pool_ = std::make_unique<ThreadPool>(NativeThreads(options.threads));
    const char* precision = std::getenv("POMONA_PRECISION");
    const bool want = options.bf16 >= 0             ? options.bf16 > 0
                      : precision && *precision ? std::string(precision) == "bf16"
                                                : true;
    ctx->bf16_ = want && ctx->caps_.bf16;
    return ctx;
  }
  POMONA_ASSIGN(InstanceBundle b, MakeInstance(validation, &dbg));
  ctx->instance_ = b.instance;
  if (validation) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(ctx->instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) return Fail("validation requested but vkCreateDebugUtilsMessengerEXT is missing");
    POMONA_VK(create(ctx->instance_, &dbg, nullptr, &ctx->messenger_), "vkCreateDebugUtilsMessengerEXT");
  }

  const uint32_t chosen = listing.selected;  // Vulkan devices come first in the listing
  if (chosen >= b.devices.size()) return Fail("the Vulkan devices changed while Pomona started");
  ctx->physical_ = b.devices[chosen];
  ctx->caps_ = ReadCapabilities(b.instance, b.devices[chosen], chosen);
  if (options.texel_element_limit)
    ctx->caps_.max_texel_buffer_elements = std::min(ctx->caps_.max_texel_buffer_elements, options.texel_element_limit);
  ctx->range_limit_ = options.storage_range_limit;
  ctx->staged_ = ctx->caps_.type == DeviceType::kDiscrete ||
                 (options.staged < 0 ? EnvFlag("POMONA_STAGED") : options.staged > 0);
  const char* sched = std::getenv("POMONA_SCHEDULE");
  const bool gpu_type = ctx->caps_.type == DeviceType::kDiscrete || ctx->caps_.type == DeviceType::kIntegrated;
  ctx->gpu_schedule_ = options.gpu_schedule >= 0 ? options.gpu_schedule > 0
                       : sched && *sched ? std::string(sched) == "gpu"
                                         : gpu_type;
  ctx->queue_family_ = static_cast<uint32_t>(ComputeQueueFamily(ctx->physical_));
  vkGetPhysicalDeviceMemoryProperties(ctx->physical_, &ctx->memory_);

  float priority = 1.0f;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = ctx->queue_family_;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  // Enable only what the device offers; kernels check caps() before using fp16/int8.
  VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  VkPhysicalDeviceVulkan11Features f11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_FEATURES};
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  VkPhysicalDeviceProperties props{};
  vkGetPhysicalDeviceProperties(ctx->physical_, &props);
  if (props.apiVersion >= VK_API_VERSION_1_2) {
    f12.shaderFloat16 = ctx->caps_.fp16;
    f12.shaderInt8 = ctx->caps_.int8;
    f11.storageBuffer16BitAccess = ctx->caps_.storage16;
    f12.pNext = &f11;
    f2.pNext = &f12;
    dci.pNext = &f2;
  }
  // The cooperative-matrix GEMM (shaders/nn/gemm_coop.comp) where the device has it.
  VkPhysicalDeviceCooperativeMatrixFeaturesNV coop{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_COOPERATIVE_MATRIX_FEATURES_NV};
  const char* coop_ext = VK_NV_COOPERATIVE_MATRIX_EXTENSION_NAME;
  if (ctx->caps_.coop_matrix) {
    coop.cooperativeMatrix = VK_TRUE;
    f12.vulkanMemoryModel = VK_TRUE;
    f11.pNext = &coop;
    dci.enabledExtensionCount = 1;
    dci.ppEnabledExtensionNames = &coop_ext;
  }
  POMONA_VK(vkCreateDevice(ctx->physical_, &dci, nullptr, &ctx->device_), "vkCreateDevice");
  vkGetDeviceQueue(ctx->device_, ctx->queue_family_, 0, &ctx->queue_);
  VkPipelineCacheCreateInfo pci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  POMONA_VK(vkCreatePipelineCache(ctx->device_, &pci, nullptr, &ctx->pipeline_cache_), "vkCreatePipelineCache");
  return ctx;
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    if (pipeline_cache_) vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

uint64_t Context::storage_range() const {
  uint64_t r = caps_.max_storage_buffer_range;
  if (range_limit_ > 0) r = std::min(r, range_limit_);
  return r;
}

int PickMemoryType(const VkPhysicalDeviceMemoryProperties& memory, uint32_t type_bits, VkMemoryPropertyFlags required,
                   VkMemoryPropertyFlags preferred, VkMemoryPropertyFlags avoid) {
  int best = -1, best_score = -1;
  for (uint32_t i = 0; i < memory.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const auto f = memory.memoryTypes[i].propertyFlags;
    if ((f & required) != required) continue;
    // Preferred bits outrank avoided ones: a host-cached readback type beats an uncached one
    // even if it is device-local.
    const int score = 2 * ((f & preferred) == preferred) + ((f & avoid) == 0);
    if (score > best_score) best = static_cast<int>(i), best_score = score;
  }
  return best;
}

int Context::FindMemoryType(uint32_t type_bits, VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred,
                            VkMemoryPropertyFlags avoid) const {
  return PickMemoryType(memory_, type_bits, required, preferred, avoid);
}

std::vector<std::string> Context::validation_messages() const {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  return messages_;
}

void Context::clear_validation_messages() {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  messages_.clear();
}

// The public entry points (pomona/context.h), for programs that see a Context only as opaque.
Result<std::shared_ptr<Context>> OpenContext(const ContextOptions& options) { return Context::Create(options); }
Result<DeviceListing> ListDevices(const ContextOptions& options) { return Context::ListDevices(options); }
const Capabilities& CapabilitiesOf(const Context& ctx) { return ctx.caps(); }

}  // namespace pomona
