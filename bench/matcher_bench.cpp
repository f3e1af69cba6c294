// Batch association throughput (pairs/s): the whole matcher (voxelisation + sparse shape
// encoder + transformer + dual-softmax, one stream, one readback) for batches of synthetic
// cluster pairs on the Vulkan device (lavapipe here) and on the native CPU backend, the latter
// beside the same model (same weights file) in PyTorch on the CPU with the same thread count,
// in one run; per-kernel time from timestamps as counters (us_<kernel> summed over the batch).
//   POMONA_BENCH_THREADS (default: LP_NUM_THREADS or the CPU count) sets torch's threads.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <thread>
#include <unistd.h>

#include "bench/bench_clouds.h"
#include "bench/bench_util.h"
#include "pomona/matcher.h"

namespace pomona::bench {

namespace {

// The model every row runs: a randomly initialised one written by tests/pipeline/matcher_golden.py
// (the PyTorch peer loads the same file) where the source tree and python3-torch are here, else
// the shipped fruitlet model (a pack: no PyTorch row). "" if neither.
std::string ModelDir() {
  static std::string dir = [] {
    const auto src = SourceDir();
    if (!src) return std::string();
    const std::string d = (std::filesystem::temp_directory_path() / ("pomona_mbench_" + std::to_string(::getpid()))).string();
    std::filesystem::create_directories(d);
    const std::string cmd = "/usr/bin/python3 " + *src + "/tests/pipeline/matcher_golden.py " + d + " 1 7 > " + d +
                            "/log.txt 2>&1";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "matcher_bench: writing the random model failed (see %s/log.txt): the shipped model runs\n",
                   d.c_str());
      return std::string();
    }
    return d;
  }();
  return dir;
}

std::string MatcherModel() { return ModelDir().empty() ? ShippedModel() : ModelDir() + "/random.safetensors"; }

int Threads() {
  if (const char* t = std::getenv("POMONA_BENCH_THREADS")) return std::atoi(t);
  if (const char* t = std::getenv("LP_NUM_THREADS")) return std::atoi(t);
  return int(std::thread::hardware_concurrency());
}

// Synthetic clusters: 4-8 fruitlets per image, 100-200 points on ellipsoid caps of ~1 cm.
std::vector<ClusterPair> SyntheticPairs(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> N(0.f, 1.f);
  std::uniform_real_distribution<float> U(0.f, 1.f);
  auto cloud = [&](float cx, float cy, float cz) {
    Cloud c(100 + rng() % 101);
    const float ax = 0.004f + 0.004f * U(rng), ay = 0.004f + 0.004f * U(rng), az = 0.004f + 0.004f * U(rng);
    for (auto& p : c) {
      float x = N(rng), y = N(rng), z = N(rng);
      const float r = std::sqrt(x * x + y * y + z * z) + 1e-9f;
      p = {cx + ax * x / r, cy + ay * y / r, cz - az * std::fabs(z / r)};
    }
    return c;
  };
  std::vector<ClusterPair> v(n);
  for (auto& p : v) {
    const int na = 4 + int(rng() % 5), nb = 4 + int(rng() % 5);
    for (int i = 0; i < na; ++i) p.a.push_back(cloud(0.02f * N(rng), 0.02f * N(rng), 0.02f * N(rng)));
    for (int i = 0; i < nb; ++i) p.b.push_back(cloud(0.02f * N(rng), 0.02f * N(rng), 0.02f * N(rng)));
  }
  return v;
}

void WritePairs(const std::vector<ClusterPair>& v, const std::string& path) {
  std::ofstream f(path, std::ios::binary);
  auto wi = [&](int32_t x) { f.write(reinterpret_cast<const char*>(&x), 4); };
  wi(int32_t(v.size()));
  for (const auto& p : v) {
    wi(int32_t(p.a.size()));
    wi(int32_t(p.b.size()));
    for (const auto* side : {&p.a, &p.b})
      for (const auto& c : *side) {
        wi(int32_t(c.size()));
        f.write(reinterpret_cast<const char*>(c.data()), c.size() * 12);
      }
  }
}

double TorchPairsPerSecond(const std::vector<ClusterPair>& v, int reps) {
  const std::string d = ModelDir(), pf = d + "/pairs_" + std::to_string(v.size()) + ".bin";
  if (d.empty()) return 0;
  WritePairs(v, pf);
  const std::string cmd = "/usr/bin/python3 " + *SourceDir() + "/bench/matcher_torch_bench.py " + d +
                          "/random.safetensors " + pf + " " + std::to_string(Threads()) + " " + std::to_string(reps);
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return 0;
  double pps = 0, sec = 0;
  if (std::fscanf(p, "pairs_per_s %lf seconds %lf", &pps, &sec) != 2) pps = 0;
  pclose(p);
  return pps;
}

// Times the matcher on ctx over n synthetic pairs: pairs/s, the summed time of all labelled
// kernels per batch, and each kernel's time (us_<label>) as counters.
void RunMatcher(benchmark::State& state, const std::shared_ptr<Context>& ctx, const std::vector<ClusterPair>& pairs) {
  auto m = Matcher::Load(ctx, MatcherModel());
  if (!m.ok()) return state.SkipWithError(m.error().c_str());
  state.SetLabel(ctx->caps().name + ", " + std::filesystem::path(MatcherModel()).filename().string());
  MatcherRunOptions o;
  o.timestamps = true;
  (*m)->Run(pairs, o).value();  // warm-up: buffers and ops sized once
  std::map<std::string, double> per;
  int iters = 0;
  double dev = 0;
  for (auto _ : state) {
    // Every batch as new pairs: the matcher keeps what it computed per fruitlet (FruitletCache),
    // which would make repeats of one batch skip the encoder; the PyTorch peer encodes each time.
    (*m)->ClearCache();
    auto r = (*m)->Run(pairs, o);
    if (!r.ok()) return state.SkipWithError(r.error().c_str());
    for (const auto& t : (*m)->timings()) {
      per[t.label] += t.ms;
      dev += t.ms;
    }
    ++iters;
  }
  state.counters["pairs/s"] = benchmark::Counter(double(pairs.size()), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["device_ms"] = dev / iters;
  // The device work per pair: dispatches and barriers (every batch encodes its fruitlets anew).
  const auto st = (*m)->stats();
  state.counters["dispatches/pair"] = double(st.dispatches) / double(st.pairs);
  state.counters["barriers/pair"] = double(st.barriers) / double(st.pairs);
  // What a barrier before every command after the first of each stream would have been.
  state.counters["serial_barriers/pair"] = double(st.commands - st.streams) / double(st.pairs);
  for (const auto& [k, ms] : per) state.counters["us_" + k] = ms * 1e3 / iters;
}

}  // namespace

static void BM_matcher_vulkan(benchmark::State& state) {
  RunMatcher(state, BenchContext(), SyntheticPairs(int(state.range(0)), 11));
}
BENCHMARK(BM_matcher_vulkan)->Arg(1)->Arg(16)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(2);

// The native CPU backend with Threads() threads, beside PyTorch CPU on the same model file, the
// same pairs and the same thread count, in the same run.
static void BM_matcher_native(benchmark::State& state) {
  static std::shared_ptr<Context> ctx = [] {
    ContextOptions o;
    o.device = Context::kNativeName;
    o.threads = unsigned(Threads());
    return Context::Create(o).value();
  }();
  const auto pairs = SyntheticPairs(int(state.range(0)), 11);
  RunMatcher(state, ctx, pairs);
  const double torch = TorchPairsPerSecond(pairs, pairs.size() >= 1024 ? 1 : 3);
  if (torch > 0) state.counters["torch_pairs/s"] = torch;  // absent without PyTorch (a pack)
  state.counters["threads"] = Threads();
}
BENCHMARK(BM_matcher_native)->Arg(1)->Arg(16)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond)
    ->UseRealTime()->MinTime(0.5);

}  // namespace pomona::bench
