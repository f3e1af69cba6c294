// pomona-bench (links the pipeline): the encoder bench runs on a dataset's extracted clouds when
// $POMONA_BENCH_CLOUDS names one, else on the golden clouds.
#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "bench/bench_clouds.h"
#include "pomona/cluster.h"

namespace pomona::bench {

constexpr size_t kClouds = 512;

const std::vector<Cloud>& BenchClouds() {
  static std::vector<Cloud> clouds = [] {
    std::vector<Cloud> out;
    const char* d = std::getenv("POMONA_BENCH_CLOUDS");
    if (!d) return GoldenClouds(kClouds);
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(d) / "clouds"))
      if (e.path().extension() == ".ply") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      auto cc = LoadClusterCloud(f);
      if (!cc.ok()) continue;
      for (const auto& fr : cc->fruitlets) {
        if (fr.points.size() < 8 || out.size() >= kClouds) continue;
        Cloud c;
        for (const auto& p : fr.points) c.push_back({p.x(), p.y(), p.z()});
        out.push_back(std::move(c));
      }
    }
    return out;
  }();
  return clouds;
}


}  // namespace pomona::bench
