// pomona extract CAPTURE --out FILE.ply [--json]: fruitlet point clouds of one capture.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "pomona/ply.h"
#include "pipeline/clouds/capture_clouds.h"
#include "runtime/context.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace {

const char* kUsage = "usage: pomona extract CAPTURE --out FILE.ply [--json]\n";

int Extract(const std::vector<std::string>& argv) {
  using namespace pomona;
  cli::Args args(argv, {"--out"}, {"--json"});
  if (args.has("--help")) {
    std::printf(
        "%s"
        "Point clouds of every fruitlet mask of a capture (METHOD-NOTES extraction: bilateral and\n"
        "discontinuity filters on the disparity - the capture's disparity.pfm, else semi-global\n"
        "matching on the masks' region - then back-projection, 0.5 mm voxels, radius outliers,\n"
        "median distance filter, >= 50 points, per-image centring), all on the Vulkan device.\n"
        "The PLY holds float x, y, z (metres, centred) and int instance (mask id); its header\n"
        "comments give the offset, the AprilTag id and every detection. --json prints a summary.\n",
        kUsage);
    return 0;
  }
  if (!args.ok() || args.positional().size() != 1 || !args.has("--out")) {
    std::fprintf(stderr, "pomona extract: %s\n%s", args.ok() ? "expected one CAPTURE and --out" : args.error().c_str(), kUsage);
    return cli::kExitUsage;
  }
  const std::string dir = args.positional()[0], out = args.get("--out");
  const bool json = args.has("--json");
  auto cap = Capture::Load(dir, CaptureFiles::ForExtraction());
  if (!cap.ok()) {
    std::fprintf(stderr, "pomona extract: %s\n", cap.error().c_str());
    return cli::kExitError;
  }
  if (cap->name.empty()) cap->name = dir;
  auto ctx = Context::Create();
  if (!ctx.ok()) {
    std::fprintf(stderr, "pomona: %s\n", ctx.error().c_str());
    return cli::kExitNoDevice;
  }
  auto res = ExtractCaptures(*ctx, {&*cap});
  if (!res.ok()) {
    std::fprintf(stderr, "pomona extract: %s\n", res.error().c_str());
    return cli::kExitError;
  }
  const auto& r = (*res)[0];
  PlyCloud ply;
  char buf[256];
  std::snprintf(buf, sizeof buf, "pomona offset %.9g %.9g %.9g", r.clouds.offset.x, r.clouds.offset.y,
                r.clouds.offset.z);
  ply.comments.push_back(buf);
  ply.comments.push_back("pomona tag_id " + (r.tag_id ? std::to_string(*r.tag_id) : std::string("none")));
  std::string dets;
  for (size_t i = 0; i < r.detections.size(); ++i) dets += (i ? "," : "") + std::to_string(r.detections[i]);
  ply.comments.push_back("pomona detections " + dets);
  for (const auto& f : r.clouds.fruitlets)
    for (const auto& p : f.points) {
      ply.points.push_back(p);
      ply.instance.push_back(f.mask_id);
    }
  auto st = WritePly(out, ply);
  if (!st.ok()) {
    std::fprintf(stderr, "pomona extract: %s\n", st.error().c_str());
    return cli::kExitError;
  }
  if (json) {
    nlohmann::json j;
    j["capture"] = dir;
    j["tag_id"] = r.tag_id ? nlohmann::json(*r.tag_id) : nlohmann::json(nullptr);
    j["offset"] = {r.clouds.offset.x, r.clouds.offset.y, r.clouds.offset.z};
    j["disparity"] = r.computed_disparity ? "semi-global" : "disparity.pfm";
    auto arr = nlohmann::json::array();
    for (const auto& f : r.clouds.fruitlets) {
      nlohmann::json e{{"mask_id", f.mask_id}, {"has_cloud", f.has_cloud}, {"points_kept", f.has_cloud ? f.kept : 0},
                       {"pixels", f.pixels}, {"backprojected", f.backprojected}, {"voxels", f.voxels},
                       {"after_outliers", f.after_outliers}};
      if (f.has_cloud) {
        e["centroid"] = {f.centroid.x, f.centroid.y, f.centroid.z};
        e["extent"] = {f.max.x - f.min.x, f.max.y - f.min.y, f.max.z - f.min.z};
      } else {
        e["centroid"] = nullptr;
        e["extent"] = nullptr;
      }
      arr.push_back(e);
    }
    j["fruitlets"] = arr;
    // Wall time per stage (ms): semi-global matching (host), refinement (device), AprilTag
    // (host), back-projection and the cloud filters (device).
    j["stage_ms"] = {{"stereo", r.times.stereo_ms}, {"refinement", r.times.refine_ms}, {"tag", r.times.tag_ms},
                     {"clouds", r.times.clouds_ms}};
    std::printf("%s\n", j.dump(2).c_str());
  }
  return 0;
}

}  // namespace

POMONA_COMMAND("extract", "fruitlet point clouds of a capture as a PLY (--json summary)", Extract);
