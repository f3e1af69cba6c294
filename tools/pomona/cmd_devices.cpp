// pomona devices [--json]: every Vulkan device and the native CPU backend, with capabilities.
#include <cstdio>

#include "runtime/cpu_features.h"
#include "runtime/context.h"
#include "runtime/device_report.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace {

int Devices(const std::vector<std::string>& args) {
  pomona::cli::Args parsed(args, {}, {"--json"});
  if (parsed.has("--help")) {
    std::printf(
        "usage: pomona devices [--json]\n"
        "Lists every Vulkan device and the native CPU backend (cpu-native) with their capabilities;\n"
        "'*' marks the one Pomona uses (discrete GPU, then integrated, then virtual, then a Vulkan\n"
        "CPU driver, then cpu-native; POMONA_DEVICE forces one, e.g. POMONA_DEVICE=cpu-native).\n");
    return 0;
  }
  if (!parsed.ok() || !parsed.positional().empty()) {
    std::fprintf(stderr, "pomona devices: %s\n", parsed.ok() ? "takes no arguments" : parsed.error().c_str());
    return pomona::cli::kExitUsage;
  }
  const bool json = parsed.has("--json");
  auto listing = pomona::Context::ListDevices();
  if (!listing.ok()) {
    std::fprintf(stderr, "pomona: %s\n", listing.error().c_str());
    return pomona::cli::kExitNoDevice;
  }
  if (json) {
    std::printf("%s\n", pomona::DevicesJson(*listing).c_str());
    return 0;
  }
  for (const auto& c : listing->devices) {
    std::printf("%s [%u] %s (%s)\n", c.index == listing->selected ? "*" : " ", c.index, c.name.c_str(),
                pomona::ToString(c.type));
    if (c.type == pomona::DeviceType::kNative) {
      std::printf("      %s: every op's native implementation on a thread pool, %.1f GiB host memory\n",
                  c.driver.c_str(), double(c.device_local_bytes) / (1 << 30));
      const pomona::Bf16Isa isa = pomona::BestBf16Isa();
      if (isa == pomona::Bf16Isa::kNone)
        std::printf("      bf16 products: none, fp32 throughout\n");
      else
        std::printf("      bf16 products: %s, the encoder's sparse convolutions and the transformer's out / fc1 / fc2 in bf16 unless POMONA_PRECISION=fp32\n",
                    isa == pomona::Bf16Isa::kAmx ? "AMX-BF16 tiles" : "AVX512-BF16");
      continue;
    }
    std::printf("      Vulkan %s, driver %s\n", c.api_version.c_str(), c.driver.c_str());
    std::printf("      subgroup %u (min %u, max %u), fp16 %s, int8 %s, shared memory %u B\n", c.subgroup_size,
                c.min_subgroup_size, c.max_subgroup_size, c.fp16 ? "yes" : "no", c.int8 ? "yes" : "no",
                c.shared_memory_bytes);
    std::printf("      workgroup <= %u invocations (%u x %u x %u), storage range %llu B, timestamps %s\n",
                c.max_workgroup_invocations, c.max_workgroup_size[0], c.max_workgroup_size[1],
                c.max_workgroup_size[2], static_cast<unsigned long long>(c.max_storage_buffer_range),
                c.timestamps ? "yes" : "no");
  }
  return 0;
}

}  // namespace

POMONA_COMMAND("devices", "list Vulkan devices and their capabilities (--json)", Devices);
