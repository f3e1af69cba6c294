// Feeds the input as a `pomona synth --params` JSON file to ParamsFromJson, then checks the
// result with ValidateParams.
#include <cstdint>
#include <string>

#include "pipeline/synth/params.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto p = pomona::ParamsFromJson(text, "fuzz/params.json");
  if (p.ok()) (void)pomona::ValidateParams(*p);
  return 0;
}
