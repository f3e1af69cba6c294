// How a Pomona process keeps its heap: a batch of captures allocates and frees tens of MB
// (images, disparities, the native backend's host buffers) capture after capture. glibc's
// defaults map each block over its mmap threshold fresh and hand freed memory back, so every
// batch paid its page faults again: half of extract-dataset's wall time on a VM, and a bench
// iteration's time depending on what ran before it in the process. The CLI and the benches
// keep every block in the heap and the heap in the process (the peak resident size grows
// ~20 %: 0.70 -> 0.82 GB on a 20-cluster orchard). A program linking the library keeps its own
// allocator's settings unless it calls this.
#pragma once

namespace pomona {

void KeepHeapInProcess();

}  // namespace pomona
