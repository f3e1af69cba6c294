// What a compute shader's SPIR-V declares about its interface: the storage-buffer bindings of
// descriptor set 0, how each is accessed (a `readonly` buffer or a sampled texel buffer is only
// read, a `writeonly` one only written), and the push-constant block (byte size and member names
// in order). Kernel checks an op's KernelSpec against it, so a C++ Push struct cannot drift from
// the shader's; Stream orders a dispatch after an earlier one only where their accesses meet.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

// How a binding is accessed, as declared (a bit set).
enum BindingAccess : uint8_t { kAccessRead = 1, kAccessWrite = 2, kAccessReadWrite = 3 };

struct ShaderInterface {
  std::vector<uint32_t> bindings;          // binding numbers used by buffers, ascending
  std::vector<uint8_t> access;             // per entry of `bindings`: BindingAccess bits
  uint32_t push_bytes = 0;                 // 0 without a push-constant block
  std::vector<std::string> push_fields;    // member names in offset order (empty if stripped)
};

Result<ShaderInterface> ReflectShader(std::span<const uint32_t> words);

}  // namespace pomona
