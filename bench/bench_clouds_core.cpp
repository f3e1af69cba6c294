// pomona-core-bench (links the core alone): the encoder bench runs on the golden clouds.
#include "bench/bench_clouds.h"

namespace pomona::bench {

const std::vector<Cloud>& BenchClouds() {
  static const std::vector<Cloud> clouds = GoldenClouds(512);
  return clouds;
}

}  // namespace pomona::bench
