// Feeds the input as a safetensors file to Weights::Open (header length, JSON header, tensor
// table), through an in-memory file it memory-maps; then reads every tensor it lists with
// Info() and Get() (with and without the expected shape).
#include <cstdint>

#include "runtime/weights.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::MemFile file;
  auto w = pomona::Weights::Open(file.Write(data, size));
  if (!w.ok()) return 0;
  for (const std::string& name : (*w)->names()) {
    auto info = (*w)->Info(name);
    if (!info.ok()) __builtin_trap();  // a listed tensor must be found
    auto all = (*w)->Get(name);
    if (!all.ok() || static_cast<int64_t>(all->size()) != (*info)->numel()) __builtin_trap();
    (void)(*w)->Get(name, (*info)->shape);
    (void)(*w)->Get(name, {1});
  }
  (void)(*w)->Info("__missing__");
  return 0;
}
