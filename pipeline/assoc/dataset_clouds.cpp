#include "pipeline/assoc/dataset_clouds.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <future>
#include <optional>
#include <thread>

#include "pipeline/clouds/cloud_ply.h"
#include "runtime/ms_since.h"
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

namespace {

using Clock = std::chrono::steady_clock;
double CpuMs(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

struct LoadedBatch {
  std::vector<Capture> captures;
  Status status;
  double read_ms = 0;  // summed over the captures
};

LoadedBatch LoadBatch(const Dataset& ds, const std::vector<std::string>& names) {
  const size_t n = names.size();
  std::vector<std::optional<Result<Capture>>> loaded(n);
  std::vector<double> ms(n, 0.0);
  ForEachOnCores(n, [&](size_t i) {
    const auto t0 = Clock::now();
    loaded[i].emplace(ds.LoadCapture(names[i], CaptureFiles::ForExtraction()));
    ms[i] = MsSince(t0);
  });
  LoadedBatch b;
  for (size_t i = 0; i < n; ++i) {
    b.read_ms += ms[i];
    if (!loaded[i]->ok()) {
      b.status = loaded[i]->error_info();
      return b;
    }
    b.captures.push_back(std::move(*loaded[i]).value());
  }
  return b;
}

}  // namespace

Status ExtractDatasetClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                            size_t batch, const std::function<void(size_t)>& progress, DatasetExtractTimes* times,
                            const CaptureCloudOptions& opt) {
  if (todo.empty()) return {};
  const auto t_start = Clock::now();
  const double cpu_start = CpuMs(CLOCK_PROCESS_CPUTIME_ID);
  if (!ctx) {
    POMONA_ASSIGN(ctx, Context::Create());
  }
  std::error_code ec;
  fs::create_directories(fs::path(ds.dir) / "clouds", ec);
  if (ec) return Fail(ds.dir + "/clouds: cannot create: " + ec.message());
  POMONA_ASSIGN(auto extractor, CaptureExtractor::Create(ctx, opt));
  batch = std::max<size_t>(1, batch);
  DatasetExtractTimes t;
  t.cores = std::max(1u, std::thread::hardware_concurrency());
  auto names = [&](size_t b0) {
    return std::vector<std::string>(todo.begin() + b0, todo.begin() + std::min(todo.size(), b0 + batch));
  };
  // The reader runs one batch ahead, the writer one behind; a failure stops at its batch, after
  // the files of every batch before it are written (std::async's futures wait when dropped).
  std::future<LoadedBatch> next = std::async(std::launch::async, LoadBatch, std::cref(ds), names(0));
  std::future<Result<double>> writing;
  // Waits for the previous batch's files (the time on the critical path, and the writer's own).
  auto written = [&]() -> Status {
    const auto t_wait = Clock::now();
    if (writing.valid()) {
      POMONA_ASSIGN(const double ms, writing.get());
      t.write_ms += ms;
    }
    t.wait_write_ms += MsSince(t_wait);
    return {};
  };
  for (size_t b0 = 0; b0 < todo.size(); b0 += batch) {
    const auto t_wait = Clock::now();
    LoadedBatch cur = next.get();
    t.wait_read_ms += MsSince(t_wait);
    POMONA_TRY(cur.status);
    t.read_ms += cur.read_ms;
    if (b0 + batch < todo.size()) next = std::async(std::launch::async, LoadBatch, std::cref(ds), names(b0 + batch));
    std::vector<const Capture*> ptrs;
    for (const auto& c : cur.captures) ptrs.push_back(&c);
    ExtractRunTimes run;
    POMONA_ASSIGN(auto clouds, extractor.Run(ptrs, &run));
    t.host_ms += run.host_ms, t.device_ms += run.device_ms;
    for (const auto& c : clouds) {
      t.stages.stereo_ms += c.times.stereo_ms, t.stages.refine_ms += c.times.refine_ms;
      t.stages.tag_ms += c.times.tag_ms, t.stages.clouds_ms += c.times.clouds_ms;
    }
    POMONA_TRY(written());
    std::vector<std::pair<std::string, PlyCloud>> files;
    for (size_t i = 0; i < cur.captures.size(); ++i)
      files.emplace_back(ExtractedCloudPath(ds, cur.captures[i].name), ToPly(clouds[i]));
    writing = std::async(std::launch::async, [files = std::move(files)]() -> Result<double> {
      const auto t0 = Clock::now();
      for (const auto& [path, ply] : files) POMONA_TRY(WritePly(path, ply));
      return MsSince(t0);
    });
    if (progress) progress(b0 + std::min(batch, todo.size() - b0));
  }
  POMONA_TRY(written());
  t.wall_ms = MsSince(t_start);
  t.cpu_ms = CpuMs(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
  if (times) *times = t;
  return {};
}

Result<std::map<int, int>> LoadDetectionLabels(const Dataset& ds, const std::string& capture) {
  const std::string path = (fs::path(ds.dir) / capture / "labels.json").string();
  if (!fs::exists(path)) return std::map<int, int>{};
  POMONA_ASSIGN(Labels l, ReadLabels(path));
  return l.detection_fruitlet;
}

}  // namespace pomona
