#include "tools/pomona/extract_missing.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "pipeline/assoc/dataset_clouds.h"
#include "tools/pomona/progress.h"

namespace pomona::cli {

std::string ExtractMissingForPairs(const Dataset& ds, const std::vector<Pair>& pairs, std::shared_ptr<Context>& ctx,
                                   const char* cmd) {
  const auto missing = CapturesToExtract(ds, pairs);
  if (missing.empty()) return "";
  std::fprintf(stderr, "pomona %s: extracting the clouds of %zu captures into %s/clouds\n", cmd, missing.size(),
               ds.dir.c_str());
  return ExtractClouds(ds, missing, ctx);
}

std::string ExtractClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                          size_t batch, const CaptureCloudOptions& opt) {
  if (todo.empty()) return "";
  ProgressBar bar(static_cast<long>(todo.size()), "captures");
  ExtractTimes sum;
  const auto t0 = std::chrono::steady_clock::now();
  auto st = ExtractDatasetClouds(ds, todo, ctx, batch, [&](size_t done) { bar.Update(static_cast<long>(done)); }, &sum, opt);
  if (!st.ok()) return st.error();
  bar.Finish();
  // Stage times summed over the captures (the host stages of a batch run on all cores at once).
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "pomona: %zu captures in %.1f s (%.0f ms each); stages summed: stereo %.1f s, refinement %.1f s, "
               "tag %.1f s, clouds %.1f s\n", todo.size(), wall, 1e3 * wall / double(todo.size()), sum.stereo_ms / 1e3,
               sum.refine_ms / 1e3, sum.tag_ms / 1e3, sum.clouds_ms / 1e3);
  return "";
}

}  // namespace pomona::cli
