// The benches allocate as the CLI does (runtime/heap_policy.h), set before main: an op's time
// then does not depend on which benches ran before it in the process.
#include "runtime/heap_policy.h"

namespace {
const bool kHeapKept = (pomona::KeepHeapInProcess(), true);
}  // namespace
