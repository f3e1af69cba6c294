// Row softmax over the matcher's score rows (pairs x 12 rows of 12) on both backends (Vulkan
// device, native CPU) beside the CPU reference on the same data, same run.
#include "bench/bench_util.h"
#include "kernels/nn/softmax.h"

namespace pomona::bench {
namespace {

constexpr uint32_t kD = 12;  // MAX_TOKENS per image

void Args(benchmark::internal::Benchmark* b) {
  for (int pairs : {1, 256, 4096, 65536}) b->Arg(pairs);
  b->ArgName("pairs")->Unit(benchmark::kMillisecond)->UseRealTime();
}

void BM_softmax(benchmark::State& state, ContextFn make_ctx) {
  auto ctx = make_ctx();
  const uint64_t rows = static_cast<uint64_t>(state.range(0)) * kD;
  auto x = Buffer::FromHost<float>(ctx, RandomVec(rows * kD, 1, -5, 5)).value();
  auto y = Buffer::Create(ctx, rows * kD * 4).value();
  auto op = Softmax::Create(ctx, kD).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, *x, *y, rows).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 0, 8.0 * rows * kD);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_softmax, vulkan, &BenchContext)->Apply(Args);
BENCHMARK_CAPTURE(BM_softmax, native, &NativeBenchContext)->Apply(Args);

// The plain reference: single-threaded (not threadable as written).
void BM_softmax_cpu(benchmark::State& state) {
  const uint64_t rows = static_cast<uint64_t>(state.range(0)) * kD;
  auto x = RandomVec(rows * kD, 1, -5, 5);
  std::vector<float> y(rows * kD);
  for (auto _ : state) {
    Softmax::Reference(x.data(), y.data(), rows, kD);
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["GB/s_wall"] = benchmark::Counter(8.0 * rows * kD * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_softmax_cpu)->Apply(Args);

}  // namespace
}  // namespace pomona::bench
