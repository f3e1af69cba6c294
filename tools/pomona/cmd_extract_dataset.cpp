// pomona extract-dataset DATASET [--batch N] [--force] [--matcher census|opencv] [--json]
// Extracts the fruitlet clouds of every image capture of a dataset into DATASET/clouds/,
// a batch of captures per device submission; captures already extracted are skipped unless
// --force. Scan captures (clouds.ply) need no extraction.
#include <cstdio>

#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/extract_missing.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona extract-dataset DATASET [--batch N] [--force] [--matcher census|opencv] [--json]\n"
    "  --matcher  the semi-global matcher where a capture has no disparity.pfm: census SGM (the default)\n"
    "             or OpenCV's StereoSGBM\n"
    "  --json     where the time went as one JSON line on stdout: the critical path (adds up to the\n"
    "             wall time), each stage summed over the captures, CPU time and idle core time\n";

int ExtractDataset(const std::vector<std::string>& argv) {
  Args args(argv, {"--batch", "--matcher"}, {"--force", "--json"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 1) {
    std::fprintf(stderr, "pomona extract-dataset: %s\n%s", args.ok() ? "expected one DATASET" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return std::fprintf(stderr, "pomona extract-dataset: %s\n", ds.error().c_str()), kExitError;
  const auto todo = CapturesToExtract(*ds, ds->captures, args.has("--force"));
  if (todo.empty()) return std::fprintf(stderr, "pomona extract-dataset: nothing to extract\n"), kExitOk;
  const auto batch_opt = args.integer("--batch", 8, 1);
  if (!batch_opt.ok()) return std::fprintf(stderr, "pomona extract-dataset: %s\n", batch_opt.error().c_str()), kExitUsage;
  CaptureCloudOptions opt;
  const auto matcher = MatcherOption(args);
  if (!matcher.ok()) return std::fprintf(stderr, "pomona extract-dataset: %s\n%s", matcher.error().c_str(), kUsage), kExitUsage;
  opt.sgbm.matcher = *matcher;
  std::shared_ptr<Context> ctx;
  const std::string err = ExtractClouds(*ds, todo, ctx, static_cast<size_t>(*batch_opt), opt, args.has("--json"));
  if (!err.empty()) return std::fprintf(stderr, "\npomona extract-dataset: %s\n", err.c_str()), ExitCodeFor(err);
  std::fprintf(stderr, "pomona extract-dataset: %zu captures extracted into %s/clouds\n", todo.size(), ds->dir.c_str());
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("extract-dataset", "extract the fruitlet clouds of every capture of a dataset", pomona::cli::ExtractDataset);
