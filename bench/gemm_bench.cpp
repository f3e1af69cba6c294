// GEMM at the matcher's shapes (M = pairs x 16 tokens, K x N = 256x256 and 256x512) on the
// device beside Eigen on the same data in the same run. Eigen uses every core (OpenMP).
#include <Eigen/Core>

#include "bench/bench_util.h"
#include "kernels/gemm.h"

namespace pomona::bench {
namespace {

constexpr int kTokensPerPair = 16;  // 8 fruitlets per image, two images

void Args(benchmark::internal::Benchmark* b) {
  for (int pairs : {1, 16, 256, 4096})
    for (int n : {256, 512}) b->Args({pairs, n});
  b->ArgNames({"pairs", "N"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

void GemmVulkan(benchmark::State& state, int tiled) {
  auto ctx = BenchContext();
  const uint64_t M = static_cast<uint64_t>(state.range(0)) * kTokensPerPair;
  const uint32_t N = static_cast<uint32_t>(state.range(1)), K = 256;
  auto x = Buffer::FromHost<float>(ctx, RandomVec(M * K, 1)).value();
  auto w = Buffer::FromHost<float>(ctx, RandomVec(uint64_t{N} * K, 2)).value();
  auto b = Buffer::FromHost<float>(ctx, RandomVec(N, 3)).value();
  auto y = Buffer::Create(ctx, M * N * 4).value();
  GemmOptions o;
  o.tiled = tiled;
  auto op = Gemm::Create(ctx, N, K, o).value();
  auto s = Stream::Create(ctx, {.timestamps = true}).value();
  BufferView bv(*b);
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, *x, *w, &bv, *y, M).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 2.0 * M * N * K, 0);
}

void BM_gemm_vulkan_direct(benchmark::State& s) { GemmVulkan(s, 0); }
void BM_gemm_vulkan_tiled(benchmark::State& s) { GemmVulkan(s, 1); }
BENCHMARK(BM_gemm_vulkan_direct)->Apply(Args);
BENCHMARK(BM_gemm_vulkan_tiled)->Apply(Args);

void BM_gemm_eigen(benchmark::State& state) {
  const uint64_t M = static_cast<uint64_t>(state.range(0)) * kTokensPerPair;
  const uint32_t N = static_cast<uint32_t>(state.range(1)), K = 256;
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  auto xv = RandomVec(M * K, 1), wv = RandomVec(uint64_t{N} * K, 2), bv = RandomVec(N, 3);
  Eigen::Map<const Mat> X(xv.data(), static_cast<Eigen::Index>(M), K), W(wv.data(), N, K);
  Eigen::Map<const Eigen::RowVectorXf> B(bv.data(), N);
  Mat Y(static_cast<Eigen::Index>(M), N);
  // Compiled here with OpenMP, so Eigen uses every core.
  for (auto _ : state) {
    Y.noalias() = X * W.transpose();
    Y.rowwise() += B;
    benchmark::DoNotOptimize(Y.data());
  }
  state.counters["threads"] = Eigen::nbThreads();
  state.counters["GFLOP/s_wall"] =
      benchmark::Counter(2.0 * M * N * K * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_gemm_eigen)->Apply(Args);

}  // namespace
}  // namespace pomona::bench
