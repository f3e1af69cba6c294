// pomona-core-info: the lean core's view of a machine, for tools/gpu-check.sh, linking the core
// alone so that it runs where the pipeline's libraries are absent (the pack).
//   pomona-core-info                     one JSON object: the devices (as `pomona devices
//                                        --json`), the one the op tests run on, whether the
//                                        Khronos validation layer loads, the native backend's
//                                        GEMMs, the CPU's bf16 tiles
//   pomona-core-info --gtest-summary F   a GoogleTest JSON report F summarised: counts, the
//                                        failed tests with their first message, the skipped ones
//                                        with the capability they lack; exit 1 on a failure or on a
//                                        skip that names no capability the device lacks (the
//                                        "lacks_capability" property of tests/harness.h's
//                                        POMONA_SKIP_LACKING)
//   pomona-core-info --json-or-null F    F's JSON if it parses, else null (a report cut short)
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "kernels/cpu/sgemm.h"
#include "runtime/context.h"
#include "runtime/cpu_features.h"
#include "runtime/device_report.h"

namespace {

using nlohmann::json;

bool ReadJson(const char* path, json* out) {
  std::ifstream f(path);
  if (!f) return false;
  std::stringstream s;
  s << f.rdbuf();
  *out = json::parse(s.str(), nullptr, false);
  return !out->is_discarded();
}

// The first failure's message of a test case.
std::string FirstMessage(const json& t) {
  if (t.contains("failures") && t["failures"].is_array() && !t["failures"].empty())
    return t["failures"][0].value("failure", "");
  return "";
}

int GtestSummary(const char* path) {
  json r;
  if (!ReadJson(path, &r)) {
    std::printf("%s\n", json({{"error", std::string("no complete GoogleTest report in ") + path}}).dump().c_str());
    return 1;
  }
  json failed = json::array(), skipped = json::array(), refused = json::array();
  int ran = 0, passed = 0;
  for (const auto& suite : r.value("testsuites", json::array()))
    for (const auto& t : suite.value("testsuite", json::array())) {
      const std::string name = suite.value("name", "") + "." + t.value("name", "");
      const std::string result = t.value("result", ""), status = t.value("status", "");
      if (status == "NOTRUN") continue;
      ++ran;
      const std::string msg = FirstMessage(t);
      if (result == "SKIPPED") {
        const std::string lacks = t.value("lacks_capability", "");
        skipped.push_back({{"name", name}, {"lacks_capability", lacks}});
        if (lacks.empty()) refused.push_back(name);
      } else if (t.contains("failures")) {
        failed.push_back({{"name", name}, {"message", msg.substr(0, 2000)}});
      } else {
        ++passed;
      }
    }
  const json out = {{"ran", ran},      {"passed", passed},   {"failed", failed},
                    {"skipped", skipped}, {"skips_refused", refused}};
  std::printf("%s\n", out.dump(2).c_str());
  return failed.empty() && refused.empty() && ran > 0 ? 0 : 1;
}

int JsonOrNull(const char* path) {
  json j;
  std::printf("%s\n", ReadJson(path, &j) ? j.dump(2).c_str() : "null");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd == "--gtest-summary" && argc == 3) return GtestSummary(argv[2]);
  if (cmd == "--json-or-null" && argc == 3) return JsonOrNull(argv[2]);
  if (argc > 1) {
    std::fprintf(stderr, "usage: pomona-core-info [--gtest-summary FILE | --json-or-null FILE]\n");
    return 64;
  }
  json info = {{"version", POMONA_VERSION},
               {"validation_layer", pomona::Context::ValidationLayerAvailable()},
               {"native_gemm", pomona::SgemmBackend()},
               {"bf16_isa", pomona::ToString(pomona::BestBf16Isa())}};
  auto listing = pomona::Context::ListDevices();
  if (!listing.ok()) {
    info["devices"] = nullptr;
    info["error"] = listing.error();
    std::printf("%s\n", info.dump(2).c_str());
    return pomona::Context::kNoDeviceExitCode;
  }
  info["devices"] = json::parse(pomona::DevicesJson(*listing));
  // The device the op tests and benches run on: the best Vulkan device ($POMONA_DEVICE wins).
  pomona::ContextOptions vulkan;
  vulkan.vulkan = true;
  if (auto pick = pomona::Context::ListDevices(vulkan); pick.ok())
    for (const auto& c : pick->devices)
      if (c.index == pick->selected) {
        info["vulkan_device_name"] = c.name;
        info["vulkan_device_type"] = pomona::ToString(c.type);
      }
  std::printf("%s\n", info.dump(2).c_str());
  return 0;
}
