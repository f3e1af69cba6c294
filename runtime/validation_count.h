// Vulkan validation messages counted over the whole process, every context together: the CLI
// fails a command that caused any (tools/pomona/main.cpp), so that a test driving the CLI under
// POMONA_VALIDATION fails on a message and does not only print it.
#pragma once
#include <cstdint>

namespace pomona {

uint64_t ProcessValidationMessages();  // runtime/context.cpp

}  // namespace pomona
