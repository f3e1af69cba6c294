// Feeds the input as a capture's masks.json (COCO instance masks, integer-list or compressed
// RLE) to ReadMasks, through an in-memory file: once with any size allowed, once requiring the
// 6x8 image size a capture would pass.
#include <cstdint>

#include "pomona/mask.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::MemFile file;
  const std::string& path = file.Write(data, size);
  auto masks = pomona::ReadMasks(path);
  if (masks.ok())
    for (const auto& m : *masks) (void)m.Area();
  (void)pomona::ReadMasks(path, 8, 6);
  return 0;
}
