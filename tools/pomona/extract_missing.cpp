#include "tools/pomona/extract_missing.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/clouds/cloud_ply.h"
#include "runtime/thread_pool.h"
#include "tools/pomona/progress.h"

namespace pomona::cli {

std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<std::string>& names, bool force) {
  std::vector<std::string> todo;
  for (const auto& name : names) {
    if (std::filesystem::exists(std::filesystem::path(ds.dir) / name / "clouds.ply")) continue;  // scan capture
    if (!force && std::filesystem::exists(ExtractedCloudPath(ds, name))) continue;
    todo.push_back(name);
  }
  return todo;
}

std::string ExtractMissingForPairs(const Dataset& ds, const std::vector<Pair>& pairs, std::shared_ptr<Context>& ctx,
                                   const char* cmd) {
  std::vector<std::string> names;
  for (const auto& p : pairs) names.insert(names.end(), {p.a, p.b});
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  const auto missing = CapturesToExtract(ds, names, false);
  if (missing.empty()) return "";
  std::fprintf(stderr, "pomona %s: extracting the clouds of %zu captures into %s/clouds\n", cmd, missing.size(),
               ds.dir.c_str());
  return ExtractClouds(ds, missing, ctx);
}

std::string ExtractClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                          size_t batch) {
  if (todo.empty()) return "";
  if (!ctx) {
    auto c = Context::Create();
    if (!c.ok()) return c.error();
    ctx = *c;
  }
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(ds.dir) / "clouds", ec);
  if (ec) return ds.dir + "/clouds: cannot create: " + ec.message();
  auto extractor = CaptureExtractor::Create(ctx);
  if (!extractor.ok()) return extractor.error();
  ProgressBar bar(static_cast<long>(todo.size()), "captures");
  ExtractTimes sum;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t b0 = 0; b0 < todo.size(); b0 += batch) {
    // Image decoding is a host stage too: the batch's captures load on every core.
    const size_t nb = std::min(todo.size(), b0 + batch) - b0;
    std::vector<std::optional<Result<Capture>>> loaded(nb);
    ForEachOnCores(nb, [&](size_t i) { loaded[i].emplace(ds.LoadCapture(todo[b0 + i])); });
    std::vector<Capture> caps;
    for (auto& c : loaded) {
      if (!c->ok()) return c->error();
      caps.push_back(std::move(*c).value());
    }
    std::vector<const Capture*> ptrs;
    for (const auto& c : caps) ptrs.push_back(&c);
    auto clouds = extractor->Run(ptrs);
    if (!clouds.ok()) return clouds.error();
    for (size_t i = 0; i < caps.size(); ++i) {
      const ExtractTimes& t = (*clouds)[i].times;
      sum.stereo_ms += t.stereo_ms, sum.refine_ms += t.refine_ms, sum.tag_ms += t.tag_ms, sum.clouds_ms += t.clouds_ms;
      auto st = WritePly(ExtractedCloudPath(ds, caps[i].name), ToPly((*clouds)[i]));
      if (!st.ok()) return st.error();
    }
    bar.Update(static_cast<long>(std::min(todo.size(), b0 + batch)));
  }
  bar.Finish();
  // Stage times summed over the captures (the host stages of a batch run on all cores at once).
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "pomona: %zu captures in %.1f s (%.0f ms each); stages summed: stereo %.1f s, refinement %.1f s, "
               "tag %.1f s, clouds %.1f s\n", todo.size(), wall, 1e3 * wall / double(todo.size()), sum.stereo_ms / 1e3,
               sum.refine_ms / 1e3, sum.tag_ms / 1e3, sum.clouds_ms / 1e3);
  return "";
}

}  // namespace pomona::cli
