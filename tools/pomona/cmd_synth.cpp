// pomona synth --out DIR [--clusters N] [--seed S] [--threads T] [--params FILE.json]
//              [--force] [--print-params]: writes a synthetic orchard dataset.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <filesystem>
#include <thread>

#include "pipeline/capture/file_util.h"
#include "pipeline/synth/synth.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/progress.h"

namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: pomona synth --out DIR [--clusters N] [--seed S] [--threads T] [--params FILE.json]\n"
    "                    [--camera-info DIR] [--force]\n"
    "       pomona synth --print-params   (every parameter with its default, as JSON)\n";

int Synth(const std::vector<std::string>& argv) {
  pomona::SynthParams p;
  pomona::cli::Args args(argv, {"--out", "--clusters", "--seed", "--threads", "--params", "--camera-info"}, {"--force", "--print-params"});
  if (args.has("--help")) {
    std::printf(
        "%s"
        "Writes a synthetic orchard: multi-day stereo captures of fruitlet clusters with masks,\n"
        "exact and noisy disparity, labels, and pairs.json. Defaults: %d clusters (about the\n"
        "paper's 1350 captures), seed 1, threads = cores. Same seed, same bytes.\n"
        "The rig is the paper's hand-held rig, built in (its calibration for the nearest date);\n"
        "--camera-info DIR takes DIR/handheld/YYYY_MM_DD.yml files instead.\n",
        kUsage, p.clusters);
    return 0;
  }
  if (!args.ok() || !args.positional().empty()) {
    std::fprintf(stderr, "pomona synth: %s\n%s", args.ok() ? "unexpected argument" : args.error().c_str(), kUsage);
    return pomona::cli::kExitUsage;
  }
  const auto clusters = args.integer("--clusters", -1, 1), seed = args.integer("--seed", -1, 0),
             threads_opt = args.integer("--threads", std::max(1u, std::thread::hardware_concurrency()), 1);
  for (const auto* r : {&clusters, &seed, &threads_opt})
    if (!r->ok()) return std::fprintf(stderr, "pomona synth: %s\n", r->error().c_str()), pomona::cli::kExitUsage;
  const std::string out = args.get("--out"), params_file = args.get("--params");
  const int threads = static_cast<int>(*threads_opt);
  const bool force = args.has("--force"), print_params = args.has("--print-params");
  if (!params_file.empty()) {
    auto text = pomona::ReadTextFile(params_file);
    if (!text.ok()) {
      std::fprintf(stderr, "pomona synth: %s\n", text.error().c_str());
      return pomona::cli::kExitError;
    }
    auto parsed = pomona::ParamsFromJson(*text, params_file, p);
    if (!parsed.ok()) {
      std::fprintf(stderr, "pomona synth: %s\n", parsed.error().c_str());
      return pomona::cli::kExitError;
    }
    p = *parsed;
  }
  if (args.has("--camera-info")) p.camera_info_dir = args.get("--camera-info");
  if (*clusters > 0) p.clusters = static_cast<int>(*clusters);
  if (*seed >= 0) p.seed = static_cast<uint64_t>(*seed);
  if (print_params) {
    std::printf("%s\n", pomona::ParamsToJson(p).c_str());
    return 0;
  }
  if (out.empty()) {
    std::fprintf(stderr, "pomona synth: --out DIR is required\n");
    return pomona::cli::kExitUsage;
  }
  std::error_code ec;
  if (fs::exists(out) && !force && !(fs::is_directory(out) && fs::is_empty(out, ec))) {
    std::fprintf(stderr, "pomona synth: %s: already exists (use --force to replace it)\n", out.c_str());
    return pomona::cli::kExitError;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<pomona::cli::ProgressBar> bar;  // the total is known at the first call
  auto progress = [&](int done, int total) {     // serialized by GenerateDataset
    if (!bar) bar.emplace(total, "captures");
    bar->Update(done);
    if (done == total) bar->Finish();
  };
  auto sum = pomona::GenerateDataset(p, out, threads, progress);
  if (!sum.ok()) {
    std::fprintf(stderr, "pomona synth: %s\n", sum.error().c_str());
    return pomona::cli::kExitError;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("wrote %s: %d clusters, %d captures, %d cross-day pairs in %.1f s (%d threads); rig: %s\n", out.c_str(),
              sum->clusters, sum->captures, sum->pairs, s, threads, sum->rig.c_str());
  return 0;
}

}  // namespace

POMONA_COMMAND("synth", "write a synthetic multi-day orchard dataset (--out DIR --clusters N --seed S)", Synth);
