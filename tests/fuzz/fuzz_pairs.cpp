// Feeds the input as a dataset's pairs.json to ReadPairs, through an in-memory file.
#include <cstdint>

#include "pipeline/capture/dataset.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::MemFile file;
  (void)pomona::ReadPairs(file.Write(data, size));
  return 0;
}
