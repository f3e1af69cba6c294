// The bilateral filter on both backends (Vulkan shader, native CPU) beside
// cv::bilateralFilter(CV_32F, 15, 1, 10) on the same disparity, same run.
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/bench_util.h"
#include "kernels/stereo/bilateral.h"

namespace pomona::bench {

static std::vector<float> Disp(int w, int h) {
  auto v = RandomVec(size_t(w) * h, 3, 200.f, 202.f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) v[size_t(y) * w + x] += (x > w / 2) ? 150.f : 0.f;
  return v;
}

static void BM_bilateral(benchmark::State& state, ContextFn make_ctx) {
  auto ctx = make_ctx();
  const int w = int(state.range(0)), h = int(state.range(1));
  auto d = Disp(w, h);
  auto op = Bilateral::Create(ctx).value();
  std::unique_ptr<Buffer> lut, scale;
  op.Upload(op.Tables(d.data(), 1, w, h), lut, scale).value();
  auto src = Buffer::FromHost<float>(ctx, d).value();
  auto dst = Buffer::Create(ctx, d.size() * 4).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, *src, *lut, *scale, *dst, w, h, 1).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 0, 8.0 * w * h);
  state.counters["Mpix/s_wall"] = benchmark::Counter(1e-6 * w * h, benchmark::Counter::kIsIterationInvariantRate);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_bilateral, vulkan, &BenchContext)->Args({640, 480})->Args({1440, 400})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_bilateral, native, &NativeBenchContext)->Args({640, 480})->Args({1440, 400})->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_bilateral_opencv(benchmark::State& state) {
  const int w = int(state.range(0)), h = int(state.range(1));
  auto d = Disp(w, h);
  cv::Mat1f src(h, w, d.data()), dst;
  // OpenCV's parallel_for_ on the native backend's thread count, so both run on the same threads.
  const int cv_threads = cv::getNumThreads();
  cv::setNumThreads(NativeBenchThreads());
  for (auto _ : state) {
    cv::bilateralFilter(src, dst, 15, 1.0, 10.0);
    benchmark::DoNotOptimize(dst.data);
  }
  state.counters["threads"] = cv::getNumThreads();
  cv::setNumThreads(cv_threads);
  state.counters["Mpix/s_wall"] = benchmark::Counter(1e-6 * w * h, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_bilateral_opencv)->Args({640, 480})->Args({1440, 400})->Args({1440, 1080})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace pomona::bench
