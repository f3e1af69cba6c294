// pomona associate A B --out matches.json [--method transformer|icp|desc|feat] [--viz OUT.png]
// Says which fruitlet of capture A (earlier) is which of capture B.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "pipeline/assoc/association_json.h"
#include "pipeline/methods/methods.h"
#include "pipeline/assoc/capture_cluster.h"
#include "pipeline/assoc/viz.h"
#include "pipeline/capture/file_util.h"
#include "pipeline/capture/image_file.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona associate CAPTURE_A CAPTURE_B --out matches.json [--method transformer|icp|desc|feat]\n"
    "                        [--model F.safetensors] [--ablation A] [--params F.json] [--viz OUT.png]\n"
    "  writes {matches: [{a_mask, b_mask, score}], unmatched_a, unmatched_b} (--out -: to stdout)\n";

int Associate(const std::vector<std::string>& argv) {
  Args args(argv, {"--out", "--method", "--model", "--ablation", "--params", "--viz"}, {});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 2 || !args.has("--out")) {
    std::fprintf(stderr, "pomona associate: %s\n%s", args.ok() ? "expected two captures and --out" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  const bool viz = args.has("--viz");
  std::vector<Capture> caps;
  for (const auto& dir : args.positional()) {
    auto c = Capture::Load(dir, CaptureFiles::ForExtraction());
    if (!c.ok()) return std::fprintf(stderr, "pomona associate: %s\n", c.error().c_str()), kExitError;
    caps.push_back(std::move(c).value());
  }
  if (viz && (caps[0].left.empty() || caps[1].left.empty())) {
    std::fprintf(stderr, "pomona associate: --viz needs image captures (%s has no left.png)\n",
                 (caps[0].left.empty() ? args.positional()[0] : args.positional()[1]).c_str());
    return kExitUsage;
  }
  std::shared_ptr<Context> ctx;
  if (!caps[0].IsScan() || !caps[1].IsScan()) {
    auto c = Context::Create();
    if (!c.ok()) return std::fprintf(stderr, "pomona: %s\n", c.error().c_str()), ExitCodeFor(c.code());
    ctx = *c;
  }
  auto clusters = CaptureClusters(ctx, {&caps[0], &caps[1]});
  if (!clusters.ok()) return std::fprintf(stderr, "pomona associate: %s\n", clusters.error().c_str()), kExitError;
  // Which capture folder each cloud came from (Feat-Assoc reads the images from there).
  for (int k = 0; k < 2; ++k) (*clusters)[k].source = args.positional()[k];
  AssociatorOptions o = MethodOptions(args);
  o.scans = caps[0].IsScan() && caps[1].IsScan();
  auto method = MakeAssociator(o, ctx);  // one device context for extraction and matching
  if (!method.ok()) return std::fprintf(stderr, "pomona associate: %s\n", method.error().c_str()), ExitCodeFor(method.code());
  auto res = (*method)->Run({{&(*clusters)[0], &(*clusters)[1]}});
  if (!res.ok()) return std::fprintf(stderr, "pomona associate: %s\n", res.error().c_str()), kExitError;
  const Association& r = (*res)[0];
  nlohmann::json j = ToJson(r);
  j["a"] = args.positional()[0];
  j["b"] = args.positional()[1];
  j["method"] = (*method)->name();
  const bool to_stdout = args.get("--out") == "-";
  Status st;
  if (to_stdout) std::fputs((j.dump(2) + "\n").c_str(), stdout);
  else st = WriteFileAtomic(args.get("--out"), j.dump(2) + "\n");
  if (!st.ok()) return std::fprintf(stderr, "pomona associate: %s\n", st.error().c_str()), kExitError;
  if (viz) {
    st = WritePng(args.get("--viz"), DrawAssociation(caps[0], caps[1], r));
    if (!st.ok()) return std::fprintf(stderr, "pomona associate: %s\n", st.error().c_str()), kExitError;
  }
  std::fprintf(to_stdout ? stderr : stdout, "%zu matches, %zu unmatched in A, %zu unmatched in B -> %s\n", r.matches.size(),
               r.unmatched_a.size(), r.unmatched_b.size(), to_stdout ? "stdout" : args.get("--out").c_str());
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("associate", "match the fruitlets of two captures (JSON; --viz picture)", pomona::cli::Associate);
