// Sparse conv gather-GEMM (the shape encoder's cost) on both backends in one run: the Vulkan
// shader at the encoder's widest layers for per-invocation tiles (rows x channel groups of 4), the
// native CPU backend on every encoder layer (bf16 tiles where the CPU has them, and fp32), beside the plain CPU reference.
// A random kernel map with 30 % of the neighbours present, as on the encoder's voxel shells.
#include "bench/bench_util.h"
#include "kernels/sparse/coord_hash.h"
#include "kernels/sparse/sparse_conv.h"
#include "runtime/thread_pool.h"

namespace pomona::bench {
namespace {

constexpr uint64_t kRows = 4096;

struct Layer {
  uint32_t cin, cout, kv;
};
// Every layer shape of the shipped encoder (16-32-64-128-256 channels); 4 and 5 are its widest.
constexpr Layer kEncoder[] = {{1, 16, 27}, {16, 32, 8}, {32, 32, 27}, {64, 64, 27}, {128, 256, 8}, {256, 256, 27}};

std::vector<uint32_t> RandomMap(uint64_t rows, uint32_t kv, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  std::uniform_int_distribution<uint32_t> pick(0, uint32_t(rows - 1));
  std::vector<uint32_t> nbr(rows * kv);
  for (auto& v : nbr) v = u(rng) < 0.3f ? pick(rng) : kEmpty;
  return nbr;
}

double Flops(const Layer& l) { return 2.0 * kRows * l.kv * 0.3 * l.cin * l.cout; }

// range(0): layer of kEncoder; with tiles, range(1): rows per invocation, range(2): channel
// groups per invocation (the Vulkan shader's tile; the native backend has none) and range(3):
// the schedule (1 fused, 2 offsets: a dispatch per kernel offset over its pair list, 3 gather: the
// GPU schedule, whose tile is its own). Counters: executed / useful multiply-adds of the schedule
// over this map ("macs_ratio").
void BM_sparse_conv(benchmark::State& state, ContextFn make_ctx, bool tiles) {
  auto ctx = make_ctx();
  const Layer l = kEncoder[state.range(0)];
  const SparseConvTile tile =
      tiles ? SparseConvTile{uint32_t(state.range(1)), uint32_t(state.range(2)), 64, SparseConvSchedule(state.range(3))}
            : SparseConvTile{};
  auto x = Buffer::FromHost<float>(ctx, RandomVec(kRows * l.cin, 1)).value();
  auto nbr = Buffer::FromHost<uint32_t>(ctx, RandomMap(kRows, l.kv, 2)).value();
  const std::vector<uint32_t> count_words = {uint32_t(kRows), 0};
  auto counts = Buffer::FromHost<uint32_t>(ctx, count_words).value();
  auto out = Buffer::Create(ctx, kRows * l.cout * 4).value();
  const SparseLevel level{nullptr, nullptr, counts.get(), 0, kRows};  // the map is given: no coordinates needed
  auto op = SparseConv::Create(ctx, l.cin, l.cout, l.kv, true, tile).value();
  op.SetWeights(RandomVec(uint64_t{l.kv} * l.cin * l.cout, 3, -0.1f, 0.1f), RandomVec(l.cout, 4)).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  // Warm-up: llvmpipe compiles a pipeline at its first dispatch, which is no kernel time.
  s->Reset().value();
  op.Record(*s, *x, *nbr, level, *out).value();
  s->Run().value();
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, *x, *nbr, level, *out).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, Flops(l), 0);
  const SparseConvMacs macs = op.CountMacs(RandomMap(kRows, l.kv, 2), kRows);
  state.counters["macs_ratio"] = double(macs.executed) / double(macs.useful);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_sparse_conv, vulkan, &BenchContext, true)
    ->ArgNames({"layer", "rows", "groups", "schedule"})
    ->Args({4, 8, 2, 1})->Args({4, 8, 4, 1})->Args({4, 4, 4, 1})->Args({4, 8, 4, 2})->Args({4, 4, 4, 2})->Args({4, 0, 0, 3})
    ->Args({5, 8, 2, 1})->Args({5, 8, 4, 1})->Args({5, 4, 4, 1})->Args({5, 8, 4, 2})->Args({5, 4, 4, 2})->Args({5, 0, 0, 3})
    ->Args({3, 8, 4, 1})->Args({3, 8, 4, 2})->Args({3, 0, 0, 3})->Args({2, 8, 4, 1})->Args({2, 8, 4, 2})->Args({2, 0, 0, 3})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_sparse_conv, native, &NativeBenchContext, false)
    ->ArgName("layer")->DenseRange(0, 5)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_sparse_conv, native_fp32, &NativeFp32BenchContext, false)
    ->ArgName("layer")->DenseRange(0, 5)->Unit(benchmark::kMillisecond)->UseRealTime();

// The plain reference at the two widest layers: single-threaded (not threadable as written).
void BM_sparse_conv_cpu(benchmark::State& state) {
  const Layer l = kEncoder[state.range(0)];
  const auto x = RandomVec(kRows * l.cin, 1);
  const auto nbr = RandomMap(kRows, l.kv, 2);
  const auto W = RandomVec(uint64_t{l.kv} * l.cin * l.cout, 3, -0.1f, 0.1f), b = RandomVec(l.cout, 4);
  std::vector<float> out;
  for (auto _ : state) {
    SparseConv::Reference(x, nbr, kRows, W, b, l.cin, l.cout, l.kv, true, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["GFLOP/s_wall"] = benchmark::Counter(Flops(l) * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_sparse_conv_cpu)->ArgName("layer")->Arg(4)->Arg(5)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace pomona::bench
