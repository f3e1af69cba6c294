// pomona batch DATASET --out results.jsonl [--pairs F] [--shard i/N] [--resume]
//              [--method transformer|icp|desc|feat] [--batch-size N] [--workers N]
// Associates every pair, batching pairs per device submission, one JSON line per pair.
// Batches run on --workers threads, each with its own device context and model (default: one
// per core on a Vulkan CPU driver; one elsewhere), and are
// written in order, so the file is the same whatever the number of workers.
// Each line is appended with one write() once its batch is done, so a killed run loses no
// finished pair; --resume drops a torn last line, skips the pairs already written and appends
// the rest in the same order, so the file ends identical to an uninterrupted run's. A second
// batch on the same file refuses while the first runs; SIGINT/SIGTERM stop after the batch in
// flight is written; a failed write (full disk) keeps every finished line.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "pipeline/assoc/association_json.h"
#include "pipeline/assoc/batch_plan.h"
#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/assoc/results_file.h"
#include "pipeline/methods/evaluate.h"
#include "pipeline/methods/methods.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/extract_missing.h"
#include "tools/pomona/ordered_workers.h"
#include "tools/pomona/progress.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona batch DATASET --out results.jsonl [--pairs pairs.json] [--shard i/N] [--resume]\n"
    "                    [--method transformer|icp|desc|feat] [--ablation A] [--model F] [--params F]\n"
    "                    [--batch-size N] [--threads N] [--workers N] [--stats]\n"
    "  --out -       the result lines on stdout (progress and counters stay on stderr; no --resume)\n"
    "  --shard i/N   run the i-th (0-based) of N disjoint contiguous slices of the pairs\n"
    "  --batch-size N  pairs per device submission (256; a batch runs on to its cluster's end, up to 1.5 N)\n"
    "  --workers N   batches in flight at once, each on its own device context (default: the\n"
    "                cores on a Vulkan CPU driver such as lavapipe, else 1)\n"
    "  --stats       one JSON line on stderr at the end: the method's device counters (submits,\n"
    "                host waits, dispatches, barriers, staged bytes; summed over workers) and per pair\n";

volatile std::sig_atomic_t g_stop_signal = 0;

struct StopOnSignals {
  StopOnSignals() {
    struct sigaction sa {};
    sa.sa_handler = [](int sig) { g_stop_signal = sig; };
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
    std::signal(SIGXFSZ, SIG_IGN);
  }
  ~StopOnSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  int signal() const { return g_stop_signal; }
  struct sigaction old_int_ {}, old_term_ {};
};

int Batch(const std::vector<std::string>& argv) {
  Args args(argv, {"--out", "--pairs", "--shard", "--method", "--ablation", "--model", "--params", "--batch-size", "--threads",
             "--workers"},
            {"--resume", "--stats"});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  if (!args.ok() || args.positional().size() != 1 || !args.has("--out")) {
    std::fprintf(stderr, "pomona batch: %s\n%s", args.ok() ? "expected DATASET and --out" : args.error().c_str(), kUsage);
    return kExitUsage;
  }
  auto ds = Dataset::Load(args.positional()[0]);
  if (!ds.ok()) return std::fprintf(stderr, "pomona batch: %s\n", ds.error().c_str()), kExitError;
  std::vector<Pair> pairs = ds->pairs;
  if (args.has("--pairs")) {
    auto p = ReadPairs(args.get("--pairs"));
    if (!p.ok()) return std::fprintf(stderr, "pomona batch: %s\n", p.error().c_str()), kExitError;
    pairs = std::move(p).value();
  }
  if (args.has("--shard")) {
    long i = -1, n = 0;
    if (std::sscanf(args.get("--shard").c_str(), "%ld/%ld", &i, &n) != 2 || n <= 0 || i < 0 || i >= n) {
      std::fprintf(stderr, "pomona batch: --shard wants i/N with 0 <= i < N, got '%s'\n", args.get("--shard").c_str());
      return kExitUsage;
    }
    const size_t lo = pairs.size() * i / n, hi = pairs.size() * (i + 1) / n;
    pairs = std::vector<Pair>(pairs.begin() + lo, pairs.begin() + hi);
  }
  const std::string out = args.get("--out");
  const bool resume = args.has("--resume");
  if (out == "-" && resume) {
    std::fprintf(stderr, "pomona batch: --resume needs a file to continue, not --out -\n%s", kUsage);
    return kExitUsage;
  }
  const bool existed = out != "-" && std::filesystem::exists(out);
  if (existed && !resume) {
    std::fprintf(stderr, "pomona batch: %s exists (use --resume to continue it, or remove it)\n", out.c_str());
    return kExitError;
  }
  AssociatorOptions o = MethodOptions(args);
  o.scans = ScanPairs(*ds, pairs);
  std::shared_ptr<Context> ctx;  // one per process, made here and handed to the method
  if (UsesDevice(o)) {
    auto c = Context::Create();
    if (!c.ok()) return std::fprintf(stderr, "pomona: %s\n", c.error().c_str()), ExitCodeFor(c.code());
    ctx = *c;
  }
  // Workers: one context per core on a Vulkan CPU driver, which overlaps one worker's host work
  // with another's dispatches (lavapipe also spreads a dispatch's workgroups over its threads, so
  // since the indirect dispatches one worker is as fast here: README); the native backend and
  // GPUs already use theirs from one.
  const bool cpu_driver = ctx && ctx->caps().type == DeviceType::kCpu;
  const auto workers_opt =
      args.integer("--workers", cpu_driver ? std::max(1u, std::min(8u, std::thread::hardware_concurrency())) : 1, 1);
  if (!workers_opt.ok()) return std::fprintf(stderr, "pomona batch: %s\n", workers_opt.error().c_str()), kExitUsage;
  std::vector<std::unique_ptr<Associator>> methods;
  for (long long w = 0; w < *workers_opt; ++w) {
    std::shared_ptr<Context> wctx = ctx;
    if (w > 0 && ctx) {
      auto c = Context::Create();
      if (!c.ok()) return std::fprintf(stderr, "pomona: %s\n", c.error().c_str()), ExitCodeFor(c.code());
      wctx = *c;
    }
    auto method = MakeAssociator(o, wctx);
    if (!method.ok()) return std::fprintf(stderr, "pomona batch: %s\n", method.error().c_str()), ExitCodeFor(method.code());
    methods.push_back(std::move(method).value());
  }
  // Captures of these pairs without extracted clouds are extracted first (DATASET/clouds/).
  if (const std::string err = ExtractMissingForPairs(*ds, pairs, ctx, "batch"); !err.empty())
    return std::fprintf(stderr, "\npomona batch: %s\n", err.c_str()), ExitCodeFor(err);
  const auto batch_opt = args.integer("--batch-size", 256, 1);
  if (!batch_opt.ok()) return std::fprintf(stderr, "pomona batch: %s\n", batch_opt.error().c_str()), kExitUsage;
  const size_t batch = static_cast<size_t>(*batch_opt);

  ResultsFile file;
  if (auto st = file.Open(out, !existed); !st.ok()) return std::fprintf(stderr, "pomona batch: %s\n", st.error().c_str()), kExitError;
  std::set<std::string> done;
  if (resume) {
    auto d = FinishedPairs(out);
    if (!d.ok()) return std::fprintf(stderr, "pomona batch: %s\n", d.error().c_str()), kExitError;
    done = std::move(d).value();
  }
  // SIGINT / SIGTERM: the batch in flight is finished and written, then the run stops;
  // SIGXFSZ ignored so that a file-size limit shows as a failed write, not a kill.
  StopOnSignals stop;
  std::vector<Pair> todo;
  for (const auto& p : pairs)
    if (!done.count(PairKey(p.a, p.b))) todo.push_back(p);
  const long already = static_cast<long>(pairs.size() - todo.size());
  ProgressBar bar(static_cast<long>(pairs.size()), "pairs");
  size_t written = 0;
  using Clock = std::chrono::steady_clock;
  const auto t_run = Clock::now();
  double load_ms = 0;
  const std::vector<std::pair<size_t, size_t>> jobs = Batches(todo, batch);
  struct Done {
    std::string error, lines;  // error empty: lines holds the batch's JSON lines
    double load_ms = 0;
  };
  // One batch on worker w: its captures' clouds loaded, its pairs associated, its lines made.
  const std::function<Done(size_t, size_t)> run = [&](size_t w, size_t job) {
    Done d;
    const size_t b0 = jobs[job].first, b1 = jobs[job].second;
    const auto t_load = Clock::now();
    std::map<std::string, ClusterCloud> clouds;
    std::vector<CloudPair> in;
    for (size_t i = b0; i < b1; ++i) {
      for (const auto& name : {todo[i].a, todo[i].b})
        if (!clouds.count(name)) {
          auto c = LoadCaptureClouds(*ds, name);
          if (!c.ok()) return d.error = c.error(), d;
          clouds[name] = std::move(c).value();
        }
      in.emplace_back(&clouds[todo[i].a], &clouds[todo[i].b]);
    }
    d.load_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_load).count();
    auto res = methods[w]->Run(in);
    if (!res.ok()) return d.error = res.error(), d;
    for (size_t i = b0; i < b1; ++i) {
      nlohmann::json j = ToJson((*res)[i - b0]);
      j["a"] = todo[i].a;
      j["b"] = todo[i].b;
      j["day_gap"] = todo[i].day_gap;
      j["split"] = todo[i].split;
      j["method"] = methods[w]->name();
      d.lines += j.dump() + "\n";
    }
    return d;
  };
  int exit_code = kExitOk;
  const std::function<bool(size_t, Done&)> consume = [&](size_t job, Done& d) {
    if (!d.error.empty()) {
      std::fprintf(stderr, "\npomona batch: %s\n", d.error.c_str());
      return exit_code = kExitError, false;
    }
    load_ms += d.load_ms;
    // Whole lines only, in one append: a kill or a full disk leaves at most a torn tail that
    // --resume drops.
    if (auto st = file.Append(d.lines); !st.ok()) {
      std::fprintf(stderr, "\npomona batch: %s; the %zu pairs finished before it are kept: --resume continues once "
                   "there is room\n", st.error().c_str(), already + written);
      return exit_code = kExitError, false;
    }
    written = jobs[job].second;
    bar.Update(already + static_cast<long>(written), already);
    if (stop.signal()) {
      std::fprintf(stderr, "\npomona batch: stopped by signal %d after %zu pairs in %s; --resume continues\n",
                   stop.signal(), already + written, out.c_str());
      return exit_code = 128 + stop.signal(), false;
    }
    return true;
  };
  RunInOrder<Done>(jobs.size(), methods.size(), run, consume);
  if (exit_code != kExitOk) return file.Abandon(), exit_code;
  file.Close();
  bar.Finish();
  std::fprintf(stderr, "pomona batch: %zu pairs written to %s (%ld already there)\n", todo.size(), out.c_str(), already);
  // Where the time went, per stage (wall clock): a slow stage shows which part to look at.
  const double total_s = std::chrono::duration<double>(Clock::now() - t_run).count();
  std::fprintf(stderr, "pomona batch: %.2f s, %.1f pairs/s; stages: clouds %.2f s", total_s,
               total_s > 0 ? double(todo.size()) / total_s : 0.0, load_ms / 1e3);
  // Several workers: each stage's time summed over them (so stages may add up to more than the
  // wall time), and each worker's note.
  std::vector<StageTime> stages;
  for (const auto& m : methods)
    for (const auto& st : m->StageTimes()) {
      auto it = std::find_if(stages.begin(), stages.end(), [&](const StageTime& t) { return t.stage == st.stage; });
      if (it == stages.end()) {
        stages.push_back(st);
      } else {
        it->ms += st.ms;
        if (!st.note.empty() && st.note != it->note) it->note += "; " + st.note;
      }
    }
  for (const auto& st : stages)
    std::fprintf(stderr, ", %s %.2f s%s", st.stage.c_str(), st.ms / 1e3, st.note.empty() ? "" : (" (" + st.note + ")").c_str());
  std::fprintf(stderr, methods.size() > 1 ? " (summed over %zu workers)\n" : "\n", methods.size());
  if (args.has("--stats")) {
    std::map<std::string, double> sum;
    for (const auto& m : methods)
      for (const auto& [k, v] : m->Counters()) sum[k] += v;
    nlohmann::json j = {{"method", methods.front()->name()}, {"workers", methods.size()}, {"pairs_written", todo.size()},
                        {"seconds", total_s}};
    for (const auto& [k, v] : sum) j[k] = v;
    if (sum.count("pairs") && sum["pairs"] > 0)
      for (const char* k : {"barriers", "dispatches", "submits", "host_waits"})
        if (sum.count(k)) j[std::string(k) + "_per_pair"] = sum[k] / sum["pairs"];
    std::fprintf(stderr, "%s\n", nlohmann::json({{"stats", j}}).dump().c_str());
  }
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("batch", "associate every pair of a dataset into JSON lines (--shard, --resume)", pomona::cli::Batch);
