// What a compute shader's SPIR-V declares about its interface: the storage-buffer bindings of
// descriptor set 0 and the push-constant block (byte size and member names in order). Kernel
// checks an op's KernelSpec against it, so a C++ Push struct cannot drift from the shader's.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

struct ShaderInterface {
  std::vector<uint32_t> bindings;          // binding numbers used by buffers, ascending
  uint32_t push_bytes = 0;                 // 0 without a push-constant block
  std::vector<std::string> push_fields;    // member names in offset order (empty if stripped)
};

Result<ShaderInterface> ReflectShader(std::span<const uint32_t> words);

}  // namespace pomona
