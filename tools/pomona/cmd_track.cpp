// pomona track --store SEASON.db CAPTURE...          captures in the order given
// pomona track --store SEASON.db --watch DIR         new capture folders as they appear
// Live tracking (pipeline/track/tracker.h): each capture is extracted, put in its cluster by
// AprilTag, associated with the cluster's track so far, given persistent fruitlet ids and
// diameters and written to the season store in one transaction; one JSON line per capture
// (capture, cluster, per-mask persistent id and score, per-stage latency) on stdout. A capture
// already in the store is a no-op (its stored ids are printed, with "already_in_store").
// A folder is a capture once its capture.json exists (Capture::Save renames a finished
// folder into place; folders named *.tmp-* are writers' temp folders and are skipped).
// SIGINT / SIGTERM finish the capture in flight and exit with 128 + signal.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <thread>

#include "pipeline/growth/growth_inputs.h"
#include "pomona/tracker.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace pomona::cli {
namespace {

namespace fs = std::filesystem;

const char* kUsage =
    "usage: pomona track --store SEASON.db CAPTURE...\n"
    "       pomona track --store SEASON.db --watch DIR [--poll-ms N] [--idle-exit S]\n"
    "                    [--history K] [--min-score S] [--method transformer|icp|desc] [--model F] [--params F] [--threads N]\n"
    "  CAPTURE: a capture folder, or a dataset folder standing for all its captures (sorted)\n"
    "  --history: captures of the cluster's track each new capture is matched against (default 9; 1 = chained pairwise)\n"
    "  --watch: capture folders of DIR (sorted by name) as they appear; --idle-exit: stop after S seconds without one\n";

volatile std::sig_atomic_t g_stop = 0;

// Capture folders of dir that are complete (capture.json written), sorted.
std::vector<std::string> ReadyCaptures(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.find(".tmp-") != std::string::npos || !it->is_directory(ec)) continue;
    if (fs::exists(it->path() / "capture.json", ec)) out.push_back(it->path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

int Track(const std::vector<std::string>& argv) {
  Args args(argv, {"--store", "--watch", "--poll-ms", "--idle-exit", "--history", "--min-score", "--method", "--model", "--params",
                   "--threads", "--ablation"},
            {});
  if (args.has("--help")) return std::printf("%s", kUsage), 0;
  const bool watch = args.has("--watch");
  if (!args.ok() || !args.has("--store") || watch == !args.positional().empty()) {
    std::fprintf(stderr, "pomona track: %s\n%s",
                 !args.ok()               ? args.error().c_str()
                 : !args.has("--store")   ? "--store SEASON.db is required"
                 : watch                  ? "give CAPTURE folders or --watch DIR, not both"
                                          : "expected CAPTURE folders or --watch DIR",
                 kUsage);
    return kExitUsage;
  }
  const auto history = args.integer("--history", 9, 1);
  const auto poll_ms = args.integer("--poll-ms", 500, 1);
  const auto idle = args.integer("--idle-exit", 0, 0);
  for (const auto* r : {&history, &poll_ms, &idle})
    if (!r->ok()) return std::fprintf(stderr, "pomona track: %s\n", r->error().c_str()), kExitUsage;
  if (watch && !fs::is_directory(args.get("--watch")))
    return std::fprintf(stderr, "pomona track: %s: not a folder\n", args.get("--watch").c_str()), kExitError;

  // Every named capture must be there before the store is opened (or made): a typo must not
  // leave a new empty store behind.
  const std::vector<std::string> dirs = watch ? std::vector<std::string>{} : ExpandCaptureFolders(args.positional());
  for (const auto& dir : dirs)
    if (std::error_code ec; !fs::exists(fs::path(dir) / "capture.json", ec)) {
      auto c = Capture::Load(dir, /*load_images=*/false);
      return std::fprintf(stderr, "pomona track: %s\n", c.ok() ? (dir + ": no capture.json").c_str() : c.error().c_str()),
             kExitError;
    }

  TrackerOptions to;
  to.method = MethodOptions(args);
  to.history = static_cast<int>(*history);
  to.min_score = std::atof(args.get("--min-score", "0").c_str());
  auto tracker = Tracker::Open(args.get("--store"), to);
  if (!tracker.ok()) return std::fprintf(stderr, "pomona track: %s\n", tracker.error().c_str()), ExitCodeFor(tracker.code());

  struct sigaction sa {};
  sa.sa_handler = [](int sig) { g_stop = sig; };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  auto add = [&](const std::string& dir) -> Result<void> {
    POMONA_ASSIGN(auto r, (*tracker)->AddCaptureFolder(dir));
    std::printf("%s\n", TrackResultJson(r).c_str());
    std::fflush(stdout);
    return {};
  };
  if (!watch) {
    for (const auto& dir : dirs) {
      if (g_stop) return std::fprintf(stderr, "pomona track: stopped by signal %d\n", int(g_stop)), 128 + g_stop;
      auto st = add(dir);
      if (!st.ok()) return std::fprintf(stderr, "pomona track: %s\n", st.error().c_str()), kExitError;
    }
    return kExitOk;
  }
  // Watch: a capture that fails to load is reported once and retried (it may be a folder still
  // being filled by a writer that does not rename).
  std::set<std::string> done, reported;
  auto last_new = std::chrono::steady_clock::now();
  while (!g_stop) {
    for (const auto& dir : ReadyCaptures(args.get("--watch"))) {
      if (g_stop) break;
      if (done.count(dir)) continue;
      auto st = add(dir);
      if (st.ok()) {
        done.insert(dir);
        last_new = std::chrono::steady_clock::now();
      } else if (reported.insert(dir).second) {
        std::fprintf(stderr, "pomona track: %s (will retry)\n", st.error().c_str());
      }
    }
    if (*idle > 0 && std::chrono::steady_clock::now() - last_new > std::chrono::seconds(*idle)) return kExitOk;
    std::this_thread::sleep_for(std::chrono::milliseconds(*poll_ms));
  }
  std::fprintf(stderr, "pomona track: stopped by signal %d\n", int(g_stop));
  return 128 + g_stop;
}

}  // namespace
}  // namespace pomona::cli

POMONA_COMMAND("track", "live tracking: each capture's fruitlets get persistent ids in a season store (SQLite)",
               pomona::cli::Track);
