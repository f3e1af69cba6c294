// Feeds the input as a capture's labels.json (ground truth) to ReadLabels, through an
// in-memory file.
#include <cstdint>

#include "pomona/labels.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::MemFile file;
  auto labels = pomona::ReadLabels(file.Write(data, size));
  if (labels.ok()) (void)labels->FruitletOf(1), (void)labels->Truth(1);
  return 0;
}
