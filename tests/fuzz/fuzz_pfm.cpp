// Feeds the input as a Portable Float Map (disparity.pfm) to ReadPfm, through an in-memory file.
#include <cstdint>

#include "pipeline/capture/pfm.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::MemFile file;
  auto img = pomona::ReadPfm(file.Write(data, size));
  if (img.ok()) (void)cv::sum(*img);
  return 0;
}
