#include <filesystem>

#include "bench/bench_clouds.h"
#include "pipeline/matcher/model_path.h"
#include "runtime/weights.h"

namespace pomona::bench {

std::string ShippedModel() {
  auto p = FindModelFile("pomona_assoc.safetensors");
  return p.ok() ? *p : std::string();
}

std::vector<Cloud> GoldenClouds(size_t n) {
  std::vector<Cloud> out;
  auto path = FindModelFile("pomona_assoc.golden.safetensors");
  if (!path.ok()) return out;
  auto w = Weights::Open(*path);
  if (!w.ok()) return out;
  auto pts = (*w)->Get("points"), counts = (*w)->Get("point_counts");
  auto info = (*w)->Info("points");
  if (!pts.ok() || !counts.ok() || !info.ok()) return out;
  // points: packed [sum of point_counts, 3], or zero-padded [F, Pmax, 3].
  const bool padded = (*info)->shape.size() == 3;
  std::vector<Cloud> distinct;
  size_t row = 0;
  for (size_t f = 0; f < counts->size(); ++f) {
    if (padded) row = f * size_t((*info)->shape[1]);
    Cloud c(static_cast<size_t>((*counts)[f]));
    for (auto& p : c) {
      p = {(*pts)[row * 3], (*pts)[row * 3 + 1], (*pts)[row * 3 + 2]};
      ++row;
    }
    if (c.size() >= 8) distinct.push_back(std::move(c));
  }
  for (size_t i = 0; !distinct.empty() && out.size() < n; ++i) out.push_back(distinct[i % distinct.size()]);
  return out;
}

std::optional<std::string> SourceDir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("POMONA_SOURCE_DIR"); env && *env) return std::string(env);
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  for (int i = 0; !ec && i < 4 && p.has_parent_path() && p.parent_path() != p; ++i)
    if (p = p.parent_path(); fs::exists(p / "bench" / "encoder_torch_bench.py") && fs::exists(p / "tools" / "train"))
      return p.string();
  return std::nullopt;
}

}  // namespace pomona::bench
