#include "runtime/heap_policy.h"

#include <cstdlib>  // defines __GLIBC__ (features.h) before the test below
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace pomona {

void KeepHeapInProcess() {
#ifdef __GLIBC__
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
}

}  // namespace pomona
