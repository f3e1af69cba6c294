// pomona stereo-eval DATASET [--matcher census|opencv] [--p1 N] [--p2 N] [--ad-cap N]
//                    [--uniqueness N] [--captures N] [--raw]
// The stereo front end against the ground-truth disparity (gt_disparity.pfm, which synthetic
// captures carry) over the masks' pixels, of the refined disparity (the matcher's own with
// --raw): end-point error, bad-1.0, bad-8.0 (gross errors: a mask's edge matched to the
// background), density, the known pixels within 1 px of the truth, and the front end's time.
// The capture's own disparity.pfm is ignored: the matcher runs on its stereo pair.
#include <chrono>
#include <cmath>
#include <cstdio>

#include "kernels/stereo/image_batch.h"
#include "pipeline/capture/dataset.h"
#include "pipeline/clouds/capture_clouds.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona stereo-eval DATASET [--matcher census|opencv] [--p1 N] [--p2 N] [--ad-cap N]\n"
    "                          [--uniqueness N] [--captures N] [--raw]\n"
    "  the front end's disparity over the masks' pixels against gt_disparity.pfm: EPE, bad-1.0,\n"
    "  bad-8.0, density (census SGM's P1, P2 and AD cap, both matchers' uniqueness)\n";

int StereoEval(const std::vector<std::string>& argv) {
  Args args(argv, {"--matcher", "--p1", "--p2", "--uniqueness", "--captures", "--ad-cap"}, {"--raw"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 1) {
    std::fprintf(stderr, "pomona stereo-eval: %s\n%s", args.ok() ? "expected one DATASET" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  CaptureCloudOptions opt;
  const auto matcher = MatcherOption(args);
  if (!matcher.ok()) return std::fprintf(stderr, "pomona stereo-eval: %s\n%s", matcher.error().c_str(), kUsage), kExitUsage;
  opt.sgbm.matcher = *matcher;
  const char* matcher_name = *matcher == StereoMatcher::kCensus ? "census" : "opencv";
  const auto p1 = args.integer("--p1", opt.sgbm.p1, 0), p2 = args.integer("--p2", opt.sgbm.p2, 0);
  const auto ad = args.integer("--ad-cap", opt.sgbm.ad_cap, 0);
  const auto uq = args.integer("--uniqueness", opt.sgbm.uniqueness, 0), most = args.integer("--captures", 1 << 30, 1);
  for (const auto* r : {&p1, &p2, &ad, &uq, &most})
    if (!r->ok()) return std::fprintf(stderr, "pomona stereo-eval: %s\n", r->error().c_str()), kExitUsage;
  opt.sgbm.p1 = uint32_t(*p1), opt.sgbm.p2 = uint32_t(*p2), opt.sgbm.ad_cap = uint32_t(*ad);
  opt.sgbm.uniqueness = int(*uq);
  opt.refine_disparity = !args.has("--raw");
  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return std::fprintf(stderr, "pomona stereo-eval: %s\n", ds.error().c_str()), kExitError;
  auto ctx = Context::Create();
  if (!ctx.ok()) return std::fprintf(stderr, "pomona: %s\n", ctx.error().c_str()), ExitCodeFor(ctx.code());
  CaptureFiles files;
  files.disparity = false;
  double err = 0, ms = 0;
  size_t known = 0, valid = 0, bad = 0, gross = 0, captures = 0;
  for (const auto& name : ds->captures) {
    if (captures >= size_t(*most)) break;
    auto c = ds->LoadCapture(name, files);
    if (!c.ok()) return std::fprintf(stderr, "pomona stereo-eval: %s\n", c.error().c_str()), kExitError;
    if (c->IsScan() || c->right.empty()) continue;
    if (c->gt_disparity.empty())
      return std::fprintf(stderr, "pomona stereo-eval: %s/%s: no gt_disparity.pfm\n", ds->dir.c_str(), name.c_str()),
             kExitError;
    const auto t0 = std::chrono::steady_clock::now();
    auto d = CaptureDisparity(*ctx, *c, opt);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!d.ok()) return std::fprintf(stderr, "pomona stereo-eval: %s\n", d.error().c_str()), kExitError;
    ++captures;
    for (const auto& m : c->masks)
      for (const auto& p : m.Pixels()) {
        const float g = c->gt_disparity(p.y, p.x), e = (*d)(p.y, p.x);
        if (!ValidDisparity(g)) continue;
        ++known;
        if (!ValidDisparity(e)) continue;
        ++valid;
        err += std::abs(double(e) - g);
        bad += std::abs(double(e) - g) > 1.0;
        gross += std::abs(double(e) - g) > 8.0;
      }
  }
  auto pct = [](size_t a, size_t b) { return b ? 100.0 * double(a) / double(b) : 0.0; };
  std::printf("%s p1 %u p2 %u ad_cap %u uniqueness %d%s: %zu captures, EPE %.3f px, bad-1.0 %.2f %%, bad-8.0 %.2f %%, density "
              "%.1f %% (good: %.1f %% of the known pixels within 1 px), %.1f ms a capture\n",
              matcher_name, opt.sgbm.p1, opt.sgbm.p2, opt.sgbm.ad_cap, opt.sgbm.uniqueness, opt.refine_disparity ? "" : " (raw)",
              captures, valid ? err / double(valid) : 0.0, pct(bad, valid), pct(gross, valid), pct(valid, known),
              pct(valid - bad, known), captures ? ms / double(captures) : 0.0);
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("stereo-eval", "the stereo front end against ground-truth disparity over the masks' pixels", pomona::cli::StereoEval);
