#include "pipeline/assoc/dataset_clouds.h"

#include <algorithm>
#include <filesystem>
#include <optional>

#include "pipeline/clouds/cloud_ply.h"
#include "runtime/thread_pool.h"

namespace pomona {

namespace fs = std::filesystem;

std::string ExtractedCloudPath(const Dataset& ds, const std::string& capture) {
  return (fs::path(ds.dir) / "clouds" / (capture + ".ply")).string();
}

Result<ClusterCloud> LoadCaptureClouds(const Dataset& ds, const std::string& capture) {
  const std::string extracted = ExtractedCloudPath(ds, capture);
  if (fs::exists(extracted)) return LoadClusterCloud(extracted);
  const std::string scan = (fs::path(ds.dir) / capture / "clouds.ply").string();
  if (fs::exists(scan)) return LoadClusterCloud(scan);
  return Fail(extracted + ": no extracted clouds for capture '" + capture + "' (run `pomona extract-dataset " +
              ds.dir + "` first)");
}

std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<std::string>& names, bool force) {
  std::vector<std::string> todo;
  for (const auto& name : names) {
    if (fs::exists(fs::path(ds.dir) / name / "clouds.ply")) continue;  // scan capture
    if (!force && fs::exists(ExtractedCloudPath(ds, name))) continue;
    todo.push_back(name);
  }
  return todo;
}

std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<Pair>& pairs) {
  std::vector<std::string> names;
  for (const auto& p : pairs) names.insert(names.end(), {p.a, p.b});
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return CapturesToExtract(ds, names, false);
}

Status ExtractDatasetClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                            size_t batch, const std::function<void(size_t)>& progress, ExtractTimes* times,
                            const CaptureCloudOptions& opt) {
  if (todo.empty()) return {};
  if (!ctx) {
    POMONA_ASSIGN(ctx, Context::Create());
  }
  std::error_code ec;
  fs::create_directories(fs::path(ds.dir) / "clouds", ec);
  if (ec) return Fail(ds.dir + "/clouds: cannot create: " + ec.message());
  POMONA_ASSIGN(auto extractor, CaptureExtractor::Create(ctx, opt));
  batch = std::max<size_t>(1, batch);
  for (size_t b0 = 0; b0 < todo.size(); b0 += batch) {
    const size_t nb = std::min(todo.size(), b0 + batch) - b0;
    std::vector<std::optional<Result<Capture>>> loaded(nb);
    ForEachOnCores(nb, [&](size_t i) { loaded[i].emplace(ds.LoadCapture(todo[b0 + i], CaptureFiles::ForExtraction())); });
    std::vector<Capture> caps;
    for (auto& c : loaded) {
      if (!c->ok()) return c->error_info();
      caps.push_back(std::move(*c).value());
    }
    std::vector<const Capture*> ptrs;
    for (const auto& c : caps) ptrs.push_back(&c);
    POMONA_ASSIGN(auto clouds, extractor.Run(ptrs));
    for (size_t i = 0; i < caps.size(); ++i) {
      if (times) {
        const ExtractTimes& t = clouds[i].times;
        times->stereo_ms += t.stereo_ms, times->refine_ms += t.refine_ms, times->tag_ms += t.tag_ms;
        times->clouds_ms += t.clouds_ms;
      }
      POMONA_TRY(WritePly(ExtractedCloudPath(ds, caps[i].name), ToPly(clouds[i])));
    }
    if (progress) progress(b0 + nb);
  }
  return {};
}

Result<std::map<int, int>> LoadDetectionLabels(const Dataset& ds, const std::string& capture) {
  const std::string path = (fs::path(ds.dir) / capture / "labels.json").string();
  if (!fs::exists(path)) return std::map<int, int>{};
  POMONA_ASSIGN(Labels l, ReadLabels(path));
  return l.detection_fruitlet;
}

}  // namespace pomona
