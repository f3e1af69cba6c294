// Elementwise add on both backends (Vulkan device, native CPU) beside a plain loop, same data,
// same run.
#include <benchmark/benchmark.h>

#include "bench/bench_util.h"
#include "kernels/nn/add.h"

namespace pomona::bench {

static void BM_add(benchmark::State& state, ContextFn make_ctx) {
  auto ctx = make_ctx();
  const uint64_t n = static_cast<uint64_t>(state.range(0));
  auto a = RandomVec(n, 1), b = RandomVec(n, 2);
  auto da = Buffer::FromHost<float>(ctx, a).value(), db = Buffer::FromHost<float>(ctx, b).value();
  auto out = Buffer::Create(ctx, n * 4).value();
  auto op = Add::Create(ctx).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, *da, *db, *out, n).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 0.0, 12.0 * n);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_add, vulkan, &BenchContext)->Arg(1 << 20)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_add, native, &NativeBenchContext)->Arg(1 << 20)->Unit(benchmark::kMillisecond)->UseRealTime();

// The plain reference loop: single-threaded (not threadable as written).
static void BM_add_cpu_loop(benchmark::State& state) {
  const uint64_t n = static_cast<uint64_t>(state.range(0));
  auto a = RandomVec(n, 1), b = RandomVec(n, 2);
  std::vector<float> out(n);
  for (auto _ : state) {
    Add::Reference(a.data(), b.data(), out.data(), n);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["GB/s_wall"] = benchmark::Counter(12.0 * n, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::kIs1000);
}
BENCHMARK(BM_add_cpu_loop)->Arg(1 << 20)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace pomona::bench
