// pomona eval DATASET --method transformer|icp|desc|feat [--split test] [--ablation A] [--json]
//                     [--plot PR.png] [--params F]
// Precision, recall and F1 (mean per pair, as the paper reports them, plus micro totals),
// overall and by day gap; optionally the paper's Fig. 3 plot of P and R against the gap.
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/methods/evaluate.h"
#include "pipeline/methods/methods.h"
#include "pipeline/capture/file_util.h"
#include "pipeline/capture/image_file.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/extract_missing.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona eval DATASET [--method transformer|icp|desc|feat] [--split test|val|train|all]\n"
    "                   [--ablation no-shape|no-pos|no-pretrain] [--model F.safetensors]\n"
    "                   [--params F.json] [--threads N] [--json] [--plot PR.png]\n";

Status Plot(const std::string& path, const std::map<int, ScoreSummary>& by_gap, const std::string& method) {
  const int W = 640, H = 420, L = 60, R = 20, T = 40, B = 50;
  cv::Mat3b img(H, W, cv::Vec3b(255, 255, 255));
  auto X = [&](double gap) { return L + (gap - 1) / 6.0 * (W - L - R); };
  auto Y = [&](double v) { return H - B - v * (H - T - B); };
  cv::rectangle(img, {L, T}, {W - R, H - B}, {0, 0, 0});
  for (int g = 1; g <= 7; ++g)
    cv::putText(img, std::to_string(g), {static_cast<int>(X(g)) - 4, H - B + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0});
  for (int k = 0; k <= 10; k += 2) {
    cv::line(img, {L, static_cast<int>(Y(k / 10.0))}, {W - R, static_cast<int>(Y(k / 10.0))}, {225, 225, 225});
    cv::putText(img, std::to_string(k * 10), {L - 30, static_cast<int>(Y(k / 10.0)) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
  }
  cv::putText(img, "days apart", {W / 2 - 40, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  cv::putText(img, method + ": precision (blue), recall (red), %", {L, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  for (int which = 0; which < 2; ++which) {
    const cv::Scalar colour = which ? cv::Scalar(40, 40, 220) : cv::Scalar(200, 90, 20);
    cv::Point prev(-1, -1);
    for (const auto& [gap, s] : by_gap) {
      cv::Point p(static_cast<int>(X(gap)), static_cast<int>(Y(which ? s.recall : s.precision)));
      cv::circle(img, p, 4, colour, cv::FILLED);
      if (prev.x >= 0) cv::line(img, prev, p, colour, 2);
      prev = p;
    }
  }
  return WritePng(path, img);
}

int Eval(const std::vector<std::string>& argv) {
  Args args(argv, {"--method", "--split", "--ablation", "--model", "--params", "--threads", "--plot"}, {"--json"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 1) {
    std::fprintf(stderr, "pomona eval: %s\n%s", args.ok() ? "expected one DATASET" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return std::fprintf(stderr, "pomona eval: %s\n", ds.error().c_str()), kExitError;
  const std::string split = args.get("--split", "test");
  auto pairs_r = SplitPairs(*ds, split);
  if (!pairs_r.ok()) return std::fprintf(stderr, "pomona eval: %s\n", pairs_r.error().c_str()), kExitError;
  const std::vector<Pair>& pairs = *pairs_r;
  AssociatorOptions o = MethodOptions(args);
  o.scans = ScanPairs(*ds, pairs);
  std::shared_ptr<Context> ctx;  // one per process, made here and handed to the method
  if (UsesDevice(o)) {
    auto c = Context::Create();
    if (!c.ok()) return std::fprintf(stderr, "pomona: %s\n", c.error().c_str()), ExitCodeFor(c.code());
    ctx = *c;
  }
  auto method = MakeAssociator(o, ctx);
  if (!method.ok()) return std::fprintf(stderr, "pomona eval: %s\n", method.error().c_str()), ExitCodeFor(method.code());
  // Captures of these pairs without extracted clouds are extracted first (DATASET/clouds/).
  if (const std::string err = ExtractMissingForPairs(*ds, pairs, ctx, "eval"); !err.empty())
    return std::fprintf(stderr, "\npomona eval: %s\n", err.c_str()), ExitCodeFor(err);
  auto report = EvaluatePairs(*ds, pairs, **method, split);
  if (!report.ok()) return std::fprintf(stderr, "pomona eval: %s\n", report.error().c_str()), kExitError;
  const ScoreSummary& overall = report->overall;
  const std::map<int, ScoreSummary>& by_gap = report->by_gap;
  const std::string name = MethodName(**method, o);
  report->method = name;
  if (args.has("--json")) {
    std::printf("%s\n", EvalReportJson(*report).dump(2).c_str());
  } else {
    std::printf("%s on %s split of %s: %d pairs\n", name.c_str(), split.c_str(), ds->dir.c_str(), overall.pairs);
    std::printf("  %-10s %6s %9s %7s %7s   (micro P / R / F1)\n", "days apart", "pairs", "precision", "recall", "F1");
    auto row = [](const std::string& label, const ScoreSummary& s) {
      std::printf("  %-10s %6d %8.1f%% %6.1f%% %6.1f%%   (%.1f / %.1f / %.1f)\n", label.c_str(), s.pairs,
                  100 * s.precision, 100 * s.recall, 100 * s.f1, 100 * s.micro_precision, 100 * s.micro_recall,
                  100 * s.micro_f1);
    };
    for (const auto& [g, s] : by_gap) row(std::to_string(g), s);
    row("all", overall);
  }
  if (args.has("--plot")) {
    auto st = Plot(args.get("--plot"), by_gap, name);
    if (!st.ok()) return std::fprintf(stderr, "pomona eval: %s\n", st.error().c_str()), kExitError;
  }
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("eval", "precision / recall / F1 of a method on a dataset split, by day gap (--plot)", pomona::cli::Eval);
