// The shape encoder alone (voxelisation + sparse convolutions + mean) on real extracted fruitlet
// clouds, with the shipped model's encoder, on both backends beside PyTorch CPU
// (tools/train/model.py encode_shapes on tools/train/sparse.py) on the same clouds and the same
// threads. The clouds are bench_clouds.h's: in pomona-bench, a dataset whose clouds are
// extracted when POMONA_BENCH_CLOUDS names one (DATASET/clouds/*.ply, e.g. `pomona synth` +
// `pomona extract-dataset`), else the shipped model's golden clouds (512, repeated).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>
#include <tuple>
#include <unistd.h>

#include "bench/bench_util.h"
#include "bench/bench_clouds.h"
#include "kernels/sparse/downsample.h"
#include "kernels/sparse/kernel_map.h"
#include "kernels/sparse/sparse_conv.h"
#include "kernels/sparse/voxelize.h"
#include "pipeline/matcher/pca_geometry.h"
#include "pomona/matcher.h"

namespace pomona::bench {
namespace {

std::string Model() { return ShippedModel(); }

void BM_encoder(benchmark::State& state, ContextFn make_ctx) {
  const auto& clouds = BenchClouds();
  if (clouds.empty()) return state.SkipWithError("no clouds: set POMONA_BENCH_CLOUDS to a dataset with extracted clouds, or POMONA_MODELS");
  auto ctx = make_ctx();
  auto m = Matcher::Load(ctx, Model());
  if (!m.ok()) return state.SkipWithError(m.error().c_str());
  (*m)->ShapeDescriptors(clouds).value();  // warm-up: buffers sized once
  for (auto _ : state) benchmark::DoNotOptimize((*m)->ShapeDescriptors(clouds).value().data());
  state.counters["descriptors/s"] = benchmark::Counter(double(clouds.size()), benchmark::Counter::kIsIterationInvariantRate);
  // One more run with each kernel's time (us_<label>, summed over its dispatches): where the
  // encoder's time goes (each sparse conv layer is labelled sparse_conv_<cin>x<cout>k<kv>).
  MatcherRunOptions timed;
  timed.timestamps = true;
  if ((*m)->ShapeDescriptors(clouds, timed).ok()) {
    std::map<std::string, double> per;
    for (const auto& t : (*m)->timings()) per[t.label] += t.ms;
    for (const auto& [k, ms] : per) state.counters["us_" + k] = ms * 1e3;
  }
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_encoder, vulkan, &BenchContext)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// Executed over useful multiply-adds of each Vulkan sparse convolution schedule through the
// shipped encoder's layers on the bench clouds (counters macs_<schedule>, and useful GMAC a
// pass). The kernel maps are the host references' (kernels/*::Reference), the fruitlets chunked
// as the encoder chunks them (MatcherRunOptions::chunk_points): the offset and gather schedules'
// counts depend only on each list's length; the fused one's on the row order, here the host's
// first-occurrence order rather than the device's.
void BM_encoder_macs(benchmark::State& state) {
  const auto& clouds = BenchClouds();
  if (clouds.empty()) return state.SkipWithError("no clouds: set POMONA_BENCH_CLOUDS to a dataset with extracted clouds, or POMONA_MODELS");
  auto ctx = BenchContext();
  auto m = Matcher::Load(ctx, Model());
  if (!m.ok()) return state.SkipWithError(m.error().c_str());
  const MatcherConfig cfg = (*m)->config();
  const auto& C = cfg.encoder_channels;
  const uint64_t chunk_points = uint64_t{1} << 18;  // a Vulkan device's chunk (MatcherRunOptions::chunk_points)
  const SparseConvSchedule schedules[] = {SparseConvSchedule::kFused, SparseConvSchedule::kOffsets, SparseConvSchedule::kGather};
  std::map<std::tuple<uint32_t, uint32_t, uint32_t, int>, SparseConv> ops;
  std::map<int, SparseConvMacs> total;
  auto count = [&](uint32_t cin, uint32_t cout, uint32_t kv, const std::vector<uint32_t>& nbr, uint64_t n) {
    for (const auto sched : schedules) {
      const auto key = std::make_tuple(cin, cout, kv, int(sched));
      if (!ops.count(key)) {
        SparseConvTile tile;
        tile.schedule = sched;
        ops.emplace(key, SparseConv::Create(ctx, cin, cout, kv, true, tile).value());
      }
      const SparseConvMacs c = ops.at(key).CountMacs(nbr, n);
      total[int(sched)].useful += c.useful;
      total[int(sched)].executed += c.executed;
    }
  };
  for (auto _ : state) {
    total.clear();
    for (size_t f = 0; f < clouds.size();) {
      std::vector<std::array<double, 4>> pts;
      for (const size_t f0 = f; f < clouds.size(); ++f) {
        if (!pts.empty() && pts.size() + clouds[f].size() > chunk_points) break;
        for (const auto& p : ShapeNormalize(clouds[f])) pts.push_back({p[0], p[1], p[2], double(f - f0)});
      }
      std::vector<Coord> level = Voxelize::Reference(pts, cfg.voxel_size);
      count(1, C[0], 27, KernelMap::Reference(level, level, 3, 1), level.size());
      for (size_t i = 0; i + 1 < C.size(); ++i) {
        const int32_t s_in = 1 << i, s_out = 2 << i;
        std::vector<Coord> next = Downsample::Reference(level, s_out);
        count(C[i], C[i + 1], 8, KernelMap::Reference(next, level, 2, s_in), next.size());
        count(C[i + 1], C[i + 1], 27, KernelMap::Reference(next, next, 3, s_out), next.size());
        level = std::move(next);
      }
    }
  }
  for (const auto sched : schedules) {
    const SparseConvMacs& t = total[int(sched)];
    state.counters[std::string("macs_") + ScheduleName(sched)] = double(t.executed) / double(std::max<uint64_t>(t.useful, 1));
  }
  state.counters["useful_GMAC"] = double(total[int(SparseConvSchedule::kGather)].useful) * 1e-9;
  state.counters["clouds"] = double(clouds.size());
  LabelBackend(state, *ctx);
}
BENCHMARK(BM_encoder_macs)->Unit(benchmark::kMillisecond)->Iterations(1);

// The Vulkan device with one context (device, queue, model) per worker, the clouds split
// between them, as `pomona batch --workers` runs: a CPU driver (lavapipe) runs each device's
// queue on one thread, so this is how it uses every core. range(0): workers (0 = one per core).
void BM_encoder_workers(benchmark::State& state) {
  const auto& clouds = BenchClouds();
  if (clouds.empty()) return state.SkipWithError("no clouds: set POMONA_BENCH_CLOUDS to a dataset with extracted clouds, or POMONA_MODELS");
  const size_t n = state.range(0) ? size_t(state.range(0)) : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::unique_ptr<Matcher>> ms;
  std::vector<std::vector<Cloud>> parts(n);
  for (size_t i = 0; i < clouds.size(); ++i) parts[i * n / clouds.size()].push_back(clouds[i]);
  for (size_t w = 0; w < n; ++w) {
    auto ctx = Context::Create({.vulkan = true});
    if (!ctx.ok()) return state.SkipWithError(ctx.error().c_str());
    auto m = Matcher::Load(*ctx, Model());
    if (!m.ok()) return state.SkipWithError(m.error().c_str());
    (*m)->ShapeDescriptors(parts[w]).value();  // warm-up: pipelines compiled, buffers sized
    ms.push_back(std::move(*m));
    if (w == 0) LabelBackend(state, **ctx);
  }
  for (auto _ : state) {
    std::vector<std::thread> th;
    for (size_t w = 0; w < n; ++w)
      th.emplace_back([&, w] { benchmark::DoNotOptimize(ms[w]->ShapeDescriptors(parts[w]).value().data()); });
    for (auto& t : th) t.join();
  }
  state.counters["descriptors/s"] = benchmark::Counter(double(clouds.size()), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["workers"] = double(n);
}
BENCHMARK(BM_encoder_workers)->ArgName("workers")->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK_CAPTURE(BM_encoder, native, &NativeBenchContext)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK_CAPTURE(BM_encoder, native_fp32, &NativeFp32BenchContext)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

// PyTorch CPU on the same clouds (bench/encoder_torch_bench.py), the native backend's threads.
void BM_encoder_torch(benchmark::State& state) {
  const auto& clouds = BenchClouds();
  if (clouds.empty()) return state.SkipWithError("no clouds: set POMONA_BENCH_CLOUDS to a dataset with extracted clouds, or POMONA_MODELS");
  const std::string f = "/tmp/pomona_encoder_bench_" + std::to_string(::getpid()) + ".bin";
  {
    std::ofstream o(f, std::ios::binary);
    const int32_t n = int32_t(clouds.size());
    o.write(reinterpret_cast<const char*>(&n), 4);
    for (const auto& c : clouds) {
      const int32_t k = int32_t(c.size());
      o.write(reinterpret_cast<const char*>(&k), 4);
      o.write(reinterpret_cast<const char*>(c.data()), c.size() * 12);
    }
  }
  double dps = 0;
  const auto src = SourceDir();
  for (auto _ : state) {
    if (!src) continue;
    const std::string cmd = "/usr/bin/python3 " + *src + "/bench/encoder_torch_bench.py " +
                            Model() + " " + f + " " + std::to_string(NativeBenchThreads()) + " 3";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p || std::fscanf(p, "descriptors_per_s %lf", &dps) != 1) dps = 0;
    if (p) pclose(p);
  }
  std::remove(f.c_str());
  if (dps <= 0) return state.SkipWithError("PyTorch peer failed (python3-torch? the source tree: POMONA_SOURCE_DIR)");
  state.counters["descriptors/s"] = dps;
  state.counters["threads"] = NativeBenchThreads();
}
BENCHMARK(BM_encoder_torch)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace
}  // namespace pomona::bench
