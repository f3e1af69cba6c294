// Feeds the input as a PLY point cloud (clouds.ply, binary or ASCII) to ReadPly, through an
// in-memory file.
#include <cstdint>

#include "pomona/ply.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::MemFile file;
  auto cloud = pomona::ReadPly(file.Write(data, size));
  if (cloud.ok() && cloud->points.size() != cloud->instance.size()) __builtin_trap();
  return 0;
}
