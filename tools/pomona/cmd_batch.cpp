// pomona batch DATASET --out results.jsonl [--pairs F] [--shard i/N] [--resume]
//              [--method transformer|icp|desc] [--batch-size N]
// Associates every pair, batching pairs per device submission, one JSON line per pair.
// Each line is appended with one write() once its batch is done, so a killed run loses no
// finished pair; --resume drops a torn last line, skips the pairs already written and appends
// the rest in the same order, so the file ends identical to an uninterrupted run's.
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "pipeline/assoc/associator.h"
#include "pipeline/assoc/dataset_clouds.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"
#include "tools/pomona/progress.h"

namespace pomona::cli {
namespace {

const char* kUsage =
    "usage: pomona batch DATASET --out results.jsonl [--pairs pairs.json] [--shard i/N] [--resume]\n"
    "                    [--method transformer|icp|desc] [--ablation A] [--model F] [--params F]\n"
    "                    [--batch-size N] [--threads N]\n"
    "  --shard i/N   run the i-th (0-based) of N disjoint contiguous slices of the pairs\n";

std::string Key(const std::string& a, const std::string& b) { return a + "\n" + b; }

// Reads the finished lines of an earlier run; truncates a torn last line.
Result<std::set<std::string>> FinishedPairs(const std::string& path) {
  std::set<std::string> done;
  std::ifstream f(path, std::ios::binary);
  if (!f) return done;
  std::string content((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  size_t good = 0, pos = 0;
  while (pos < content.size()) {
    const size_t nl = content.find('\n', pos);
    if (nl == std::string::npos) break;  // torn line: no newline yet
    try {
      auto j = nlohmann::json::parse(content.substr(pos, nl - pos));
      done.insert(Key(j.at("a"), j.at("b")));
    } catch (const std::exception&) {
      return Fail(path + ": line " + std::to_string(done.size() + 1) + " is not a result line; not resuming over it");
    }
    good = nl + 1;
    pos = nl + 1;
  }
  if (good != content.size()) std::filesystem::resize_file(path, good);
  return done;
}

int Batch(const std::vector<std::string>& argv) {
  Args args(argv, {"--out", "--pairs", "--shard", "--method", "--ablation", "--model", "--params", "--batch-size", "--threads"},
            {"--resume"});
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
  std::set<std::string> done;
  if (args.has("--resume")) {
    auto d = FinishedPairs(out);
    if (!d.ok()) return std::fprintf(stderr, "pomona batch: %s\n", d.error().c_str()), kExitError;
    done = std::move(d).value();
  } else if (std::filesystem::exists(out)) {
    std::fprintf(stderr, "pomona batch: %s exists (use --resume to continue it, or remove it)\n", out.c_str());
    return kExitError;
  }
  const AssociatorOptions o = MethodOptions(args);
  auto method = MakeAssociator(o);
  if (!method.ok()) return std::fprintf(stderr, "pomona batch: %s\n", method.error().c_str()), ExitCodeFor(method.error());

  const auto batch_opt = args.integer("--batch-size", 256, 1);
  if (!batch_opt.ok()) return std::fprintf(stderr, "pomona batch: %s\n", batch_opt.error().c_str()), kExitUsage;
  const size_t batch = static_cast<size_t>(*batch_opt);
  const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd < 0) return std::fprintf(stderr, "pomona batch: %s: cannot open for writing\n", out.c_str()), kExitError;
  std::vector<Pair> todo;
  for (const auto& p : pairs)
    if (!done.count(Key(p.a, p.b))) todo.push_back(p);
  const long already = static_cast<long>(pairs.size() - todo.size());
  ProgressBar bar(static_cast<long>(pairs.size()), "pairs");
  std::map<std::string, ClusterCloud> clouds;  // only the current batch's captures
  for (size_t b0 = 0; b0 < todo.size(); b0 += batch) {
    const size_t b1 = std::min(todo.size(), b0 + batch);
    clouds.clear();
    std::vector<CloudPair> in;
    for (size_t i = b0; i < b1; ++i) {
      for (const auto& name : {todo[i].a, todo[i].b})
        if (!clouds.count(name)) {
          auto c = LoadCaptureClouds(*ds, name);
          if (!c.ok()) return ::close(fd), std::fprintf(stderr, "\npomona batch: %s\n", c.error().c_str()), kExitError;
          clouds[name] = std::move(c).value();
        }
      in.emplace_back(&clouds[todo[i].a], &clouds[todo[i].b]);
    }
    auto res = (*method)->Run(in);
    if (!res.ok()) return ::close(fd), std::fprintf(stderr, "\npomona batch: %s\n", res.error().c_str()), kExitError;
    std::string lines;
    for (size_t i = b0; i < b1; ++i) {
      nlohmann::json j = ToJson((*res)[i - b0]);
      j["a"] = todo[i].a;
      j["b"] = todo[i].b;
      j["day_gap"] = todo[i].day_gap;
      j["split"] = todo[i].split;
      j["method"] = (*method)->name();
      lines += j.dump() + "\n";
    }
    // Whole lines only, in one append: a kill leaves at most a torn tail that --resume drops.
    if (::write(fd, lines.data(), lines.size()) != static_cast<ssize_t>(lines.size()) || ::fsync(fd) != 0)
      return ::close(fd), std::fprintf(stderr, "\npomona batch: %s: write failed\n", out.c_str()), kExitError;
    bar.Update(already + static_cast<long>(b1), already);
  }
  ::close(fd);
  bar.Finish();
  std::fprintf(stderr, "pomona batch: %zu pairs written to %s (%ld already there)\n", todo.size(), out.c_str(), already);
  return kExitOk;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("batch", "associate every pair of a dataset into JSON lines (--shard, --resume)", pomona::cli::Batch);
