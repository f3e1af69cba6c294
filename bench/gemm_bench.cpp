// GEMM at the matcher's shapes (M = pairs x 16 tokens, K x N = 256x256 and 256x512) on the
// Vulkan device and the native CPU backend beside Eigen on the same data in the same run. Eigen
// runs on as many threads as the native backend: its rows split over the same thread pool, one
// single-threaded Eigen GEMM per block (no OpenMP, so the bench links nothing beyond the core).
#include <Eigen/Core>

#include <algorithm>

#include "bench/bench_util.h"
#include "kernels/nn/gemm.h"

namespace pomona::bench {
namespace {

constexpr int kTokensPerPair = 16;  // 8 fruitlets per image, two images

void Args(benchmark::internal::Benchmark* b) {
  for (int pairs : {1, 16, 256, 4096})
    for (int n : {256, 512}) b->Args({pairs, n});
  b->ArgNames({"pairs", "N"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

// One body for both backends; the schedule picks the Vulkan shader variant (the native backend
// ignores it). The coop schedule (tensor cores, fp16 products) is skipped where the device has
// no cooperative matrices. `tiles`: the native backend's layers as the matcher packs them
// (Gemm::PackTiles: the fp32 register tiles on AVX-512); native_sgemm leaves them unpacked, so
// that each block is one Sgemm (OpenBLAS), the peer of the tiles in the same run.
void BM_gemm(benchmark::State& state, ContextFn make_ctx, GemmSchedule sched, bool tiles = true) {
  auto ctx = make_ctx();
  if (sched == GemmSchedule::kCoop && !ctx->caps().coop_matrix) {
    state.SkipWithError("no VK_NV_cooperative_matrix on this device");
    return;
  }
  const uint64_t M = static_cast<uint64_t>(state.range(0)) * kTokensPerPair;
  const uint32_t N = static_cast<uint32_t>(state.range(1)), K = 256;
  auto x = Buffer::FromHost<float>(ctx, RandomVec(M * K, 1)).value();
  const auto W = RandomVec(uint64_t{N} * K, 2);
  auto b = Buffer::FromHost<float>(ctx, RandomVec(N, 3)).value();
  auto y = Buffer::Create(ctx, M * N * 4).value();
  GemmOptions o;
  o.schedule = sched;
  auto op = Gemm::Create(ctx, N, K, o).value();
  if (tiles) op.PackTiles(W);
  auto w = Buffer::FromHost<float>(ctx, op.PackWeights(W)).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  BufferView bv(*b);
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, *x, *w, &bv, *y, M).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 2.0 * M * N * K, 0);
  LabelBackend(state, *ctx);
}

BENCHMARK_CAPTURE(BM_gemm, vulkan_direct, &BenchContext, GemmSchedule::kDirect)->Apply(Args);
BENCHMARK_CAPTURE(BM_gemm, vulkan_tiled, &BenchContext, GemmSchedule::kTiled)->Apply(Args);
BENCHMARK_CAPTURE(BM_gemm, vulkan_outer, &BenchContext, GemmSchedule::kOuter)->Apply(Args);
BENCHMARK_CAPTURE(BM_gemm, vulkan_coop, &BenchContext, GemmSchedule::kCoop)->Apply(Args);
BENCHMARK_CAPTURE(BM_gemm, native, &NativeBenchContext, GemmSchedule::kByDevice)->Apply(Args);
BENCHMARK_CAPTURE(BM_gemm, native_sgemm, &NativeBenchContext, GemmSchedule::kByDevice, false)->Apply(Args);

void BM_gemm_eigen(benchmark::State& state) {
  const uint64_t M = static_cast<uint64_t>(state.range(0)) * kTokensPerPair;
  const uint32_t N = static_cast<uint32_t>(state.range(1)), K = 256;
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  auto xv = RandomVec(M * K, 1), wv = RandomVec(uint64_t{N} * K, 2), bv = RandomVec(N, 3);
  Eigen::Map<const Mat> X(xv.data(), static_cast<Eigen::Index>(M), K), W(wv.data(), N, K);
  Eigen::Map<const Eigen::RowVectorXf> B(bv.data(), N);
  Mat Y(static_cast<Eigen::Index>(M), N);
  // The native backend's pool (every core unless $POMONA_THREADS says otherwise), so that peer
  // and native run on the same threads; blocks of at least 16 rows.
  ThreadPool& pool = NativeBenchContext()->pool();
  const uint64_t grain = std::max<uint64_t>(16, (M + pool.size() - 1) / pool.size());
  for (auto _ : state) {
    pool.ParallelFor(M, grain, [&](uint64_t lo, uint64_t hi) {
      const auto rows = static_cast<Eigen::Index>(hi - lo), first = static_cast<Eigen::Index>(lo);
      Y.middleRows(first, rows).noalias() = X.middleRows(first, rows) * W.transpose();
      Y.middleRows(first, rows).rowwise() += B;
    });
    benchmark::DoNotOptimize(Y.data());
  }
  state.counters["threads"] = pool.size();
  state.counters["GFLOP/s_wall"] =
      benchmark::Counter(2.0 * M * N * K * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_gemm_eigen)->Apply(Args);

}  // namespace
}  // namespace pomona::bench
