#include "tools/pomona/extract_missing.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "pipeline/assoc/dataset_clouds.h"
#include "tools/pomona/progress.h"

#include <nlohmann/json.hpp>

namespace pomona::cli {

std::string ExtractMissingForPairs(const Dataset& ds, const std::vector<Pair>& pairs, std::shared_ptr<Context>& ctx,
                                   const char* cmd) {
  const auto missing = CapturesToExtract(ds, pairs);
  if (missing.empty()) return "";
  std::fprintf(stderr, "pomona %s: extracting the clouds of %zu captures into %s/clouds\n", cmd, missing.size(),
               ds.dir.c_str());
  return ExtractClouds(ds, missing, ctx);
}

std::string ExtractSummary(const DatasetExtractTimes& t, size_t captures) {
  const auto s = [](double ms) { return ms / 1e3; };
  char line[640];
  std::snprintf(line, sizeof line,
                "pomona: %zu captures in %.1f s (%.0f ms each); critical path: reading %.1f s, host stages %.1f s, "
                "device stages %.1f s, writing %.1f s; summed over the captures: read %.1f s, stereo %.1f s, "
                "refinement %.1f s, tag %.1f s, clouds %.1f s, write %.1f s; CPU %.1f s of %u cores x %.1f s (idle %.1f s)",
                captures, s(t.wall_ms), t.wall_ms / double(std::max<size_t>(captures, 1)), s(t.wait_read_ms),
                s(t.host_ms), s(t.device_ms), s(t.wait_write_ms), s(t.read_ms), s(t.stages.stereo_ms),
                s(t.stages.refine_ms), s(t.stages.tag_ms), s(t.stages.clouds_ms), s(t.write_ms), s(t.cpu_ms), t.cores,
                s(t.wall_ms), s(t.idle_ms()));
  return line;
}

nlohmann::json ExtractJson(const DatasetExtractTimes& t, size_t captures) {
  return {{"captures", captures},
          {"wall_s", t.wall_ms / 1e3},
          {"ms_per_capture", t.wall_ms / double(std::max<size_t>(captures, 1))},
          {"critical_path_s",
           {{"reading", t.wait_read_ms / 1e3}, {"host_stages", t.host_ms / 1e3}, {"device_stages", t.device_ms / 1e3},
            {"writing", t.wait_write_ms / 1e3}}},
          {"stages_summed_s",
           {{"read", t.read_ms / 1e3}, {"stereo", t.stages.stereo_ms / 1e3}, {"refinement", t.stages.refine_ms / 1e3},
            {"tag", t.stages.tag_ms / 1e3}, {"clouds", t.stages.clouds_ms / 1e3}, {"write", t.write_ms / 1e3}}},
          {"cpu_s", t.cpu_ms / 1e3},
          {"cores", t.cores},
          {"idle_s", t.idle_ms() / 1e3}};
}

std::string ExtractClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                          size_t batch, const CaptureCloudOptions& opt, bool json) {
  if (todo.empty()) return "";
  ProgressBar bar(static_cast<long>(todo.size()), "captures");
  DatasetExtractTimes t;
  auto st = ExtractDatasetClouds(ds, todo, ctx, batch, [&](size_t done) { bar.Update(static_cast<long>(done)); }, &t, opt);
  if (!st.ok()) return st.error();
  bar.Finish();
  std::fprintf(stderr, "%s\n", ExtractSummary(t, todo.size()).c_str());
  if (json) std::printf("%s\n", ExtractJson(t, todo.size()).dump().c_str());
  return "";
}

}  // namespace pomona::cli
