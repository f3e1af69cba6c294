// pomona extract-dataset DATASET [--batch N] [--force]
// Extracts the fruitlet clouds of every image capture of a dataset into DATASET/clouds/,
// a batch of captures per device submission; captures already extracted are skipped unless
// --force. Scan captures (clouds.ply) need no extraction.
#include <cstdio>
#include <filesystem>

#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/clouds/cloud_ply.h"
#include "runtime/context.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/progress.h"

namespace pomona::cli {
namespace {

const char* kUsage = "usage: pomona extract-dataset DATASET [--batch N] [--force]\n";

int ExtractDataset(const std::vector<std::string>& argv) {
  Args args(argv, {"--batch"}, {"--force"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 1) {
    std::fprintf(stderr, "pomona extract-dataset: %s\n%s", args.ok() ? "expected one DATASET" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return std::fprintf(stderr, "pomona extract-dataset: %s\n", ds.error().c_str()), kExitError;
  std::vector<std::string> todo;
  for (const auto& name : ds->captures) {
    if (std::filesystem::exists(std::filesystem::path(ds->dir) / name / "clouds.ply")) continue;  // scan capture
    if (!args.has("--force") && std::filesystem::exists(ExtractedCloudPath(*ds, name))) continue;
    todo.push_back(name);
  }
  if (todo.empty()) return std::fprintf(stderr, "pomona extract-dataset: nothing to extract\n"), kExitOk;
  auto ctx = Context::Create();
  if (!ctx.ok()) return std::fprintf(stderr, "pomona: %s\n", ctx.error().c_str()), ExitCodeFor(ctx.error());
  std::filesystem::create_directories(std::filesystem::path(ds->dir) / "clouds");
  const auto batch_opt = args.integer("--batch", 8, 1);
  if (!batch_opt.ok()) return std::fprintf(stderr, "pomona extract-dataset: %s\n", batch_opt.error().c_str()), kExitUsage;
  const size_t batch = static_cast<size_t>(*batch_opt);
  ProgressBar bar(static_cast<long>(todo.size()), "captures");
  for (size_t b0 = 0; b0 < todo.size(); b0 += batch) {
    std::vector<Capture> caps;
    for (size_t i = b0; i < std::min(todo.size(), b0 + batch); ++i) {
      auto c = ds->LoadCapture(todo[i]);
      if (!c.ok()) return std::fprintf(stderr, "\npomona extract-dataset: %s\n", c.error().c_str()), kExitError;
      caps.push_back(std::move(c).value());
    }
    std::vector<const Capture*> ptrs;
    for (const auto& c : caps) ptrs.push_back(&c);
    auto clouds = ExtractCaptures(*ctx, ptrs);
    if (!clouds.ok()) return std::fprintf(stderr, "\npomona extract-dataset: %s\n", clouds.error().c_str()), kExitError;
    for (size_t i = 0; i < caps.size(); ++i) {
      auto st = WritePly(ExtractedCloudPath(*ds, caps[i].name), ToPly((*clouds)[i]));
      if (!st.ok()) return std::fprintf(stderr, "\npomona extract-dataset: %s\n", st.error().c_str()), kExitError;
    }
    bar.Update(static_cast<long>(std::min(todo.size(), b0 + batch)));
  }
  bar.Finish();
  std::fprintf(stderr, "pomona extract-dataset: %zu captures extracted into %s/clouds\n", todo.size(), ds->dir.c_str());
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("extract-dataset", "extract the fruitlet clouds of every capture of a dataset", pomona::cli::ExtractDataset);
