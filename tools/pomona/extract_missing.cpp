#include "tools/pomona/extract_missing.h"

#include <filesystem>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/clouds/cloud_ply.h"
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
  ProgressBar bar(static_cast<long>(todo.size()), "captures");
  for (size_t b0 = 0; b0 < todo.size(); b0 += batch) {
    std::vector<Capture> caps;
    for (size_t i = b0; i < std::min(todo.size(), b0 + batch); ++i) {
      auto c = ds.LoadCapture(todo[i]);
      if (!c.ok()) return c.error();
      caps.push_back(std::move(c).value());
    }
    std::vector<const Capture*> ptrs;
    for (const auto& c : caps) ptrs.push_back(&c);
    auto clouds = ExtractCaptures(ctx, ptrs);
    if (!clouds.ok()) return clouds.error();
    for (size_t i = 0; i < caps.size(); ++i) {
      auto st = WritePly(ExtractedCloudPath(ds, caps[i].name), ToPly((*clouds)[i]));
      if (!st.ok()) return st.error();
    }
    bar.Update(static_cast<long>(std::min(todo.size(), b0 + batch)));
  }
  bar.Finish();
  return "";
}

}  // namespace pomona::cli
