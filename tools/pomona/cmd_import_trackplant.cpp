// pomona import-trackplant DIR --out DATASET [--force]: TrackPlant3D scans as scan captures.
#include <cstdio>
#include <filesystem>

#include "pipeline/capture/trackplant_import.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace {

const char* kUsage = "usage: pomona import-trackplant DIR --out DATASET [--force]\n";

int ImportTrackPlantCmd(const std::vector<std::string>& argv) {
  pomona::cli::Args args(argv, {"--out"}, {"--force"});
  if (args.has("--help")) {
    std::printf(
        "%s"
        "Turns TrackPlant3D scans (DIR/**/<n>_<plant>_D<dd>.txt, lines 'x y z label') into scan\n"
        "captures (clouds.ply with an instance field, labels.json, capture.json) and pairs.json of\n"
        "same-plant scan pairs (day_gap from the D index; split by plant 60/20/20 per species).\n",
        kUsage);
    return 0;
  }
  if (!args.ok() || args.positional().size() != 1 || !args.has("--out")) {
    std::fprintf(stderr, "pomona import-trackplant: %s\n%s", args.ok() ? "DIR and --out DATASET are required" : args.error().c_str(), kUsage);
    return pomona::cli::kExitUsage;
  }
  const std::string src = args.positional()[0], out = args.get("--out");
  const bool force = args.has("--force");
  std::error_code ec;
  if (std::filesystem::exists(out) && !force && !std::filesystem::is_empty(out, ec)) {
    std::fprintf(stderr, "pomona import-trackplant: %s: already exists (use --force to replace it)\n", out.c_str());
    return pomona::cli::kExitError;
  }
  auto r = pomona::ImportTrackPlant(src, out);
  if (!r.ok()) {
    std::fprintf(stderr, "pomona import-trackplant: %s\n", r.error().c_str());
    return pomona::cli::kExitError;
  }
  std::printf("wrote %s: %d plants, %d scans, %d same-plant pairs\n", out.c_str(), r->plants, r->scans, r->pairs);
  return 0;
}

}  // namespace

POMONA_COMMAND("import-trackplant", "import TrackPlant3D scans as a scan dataset (DIR --out DATASET)", ImportTrackPlantCmd);
