// Voxel grid and radius outlier removal on both backends (Vulkan device, native CPU) beside
// pcl::VoxelGrid and pcl::RadiusOutlierRemoval, same fruitlet-like clouds (8 fruitlets), same
// run. Both PCL filters are single-threaded (they have no thread count to set).
#include <benchmark/benchmark.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

#include <cmath>
#include <random>

#include "bench/bench_util.h"
#include "kernels/cloud/radius_outlier.h"
#include "kernels/cloud/voxel_grid.h"

namespace pomona::bench {
namespace {

constexpr int kFruitlets = 8;

// n points per fruitlet on noisy sphere caps, 4 floats each, fruitlets back to back.
std::vector<float> Fruitlets(size_t n, float noise) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> g(0.f, 1.f);
  std::vector<float> p;
  for (int f = 0; f < kFruitlets; ++f) {
    const float cx = 0.03f * f, cz = 0.3f, r = 0.008f;
    for (size_t i = 0; i < n; ++i) {
      const float th = 1.57f * u(rng), ph = 6.283f * u(rng);
      p.insert(p.end(), {cx + r * std::sin(th) * std::cos(ph) + noise * g(rng), r * std::sin(th) * std::sin(ph),
                         cz - r * std::cos(th) + noise * g(rng), 1.f});
    }
  }
  return p;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr Cloud(const float* p, size_t n) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  for (size_t i = 0; i < n; ++i) c->push_back({p[4 * i], p[4 * i + 1], p[4 * i + 2]});
  return c;
}

}  // namespace

static void BM_voxel_grid(benchmark::State& state, ContextFn make_ctx) {
  auto ctx = make_ctx();
  const size_t n = size_t(state.range(0));
  auto pts = Fruitlets(n, 0.0003f);
  auto L = CloudLayout::Build({kFruitlets}, std::vector<uint32_t>(kFruitlets, uint32_t(n)), {});
  auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
  auto op = VoxelGrid::Create(ctx).value();
  auto ws = op.MakeWorkspace(LB).value();
  auto in = Buffer::FromHost<float>(ctx, pts).value();
  auto out = Buffer::Create(ctx, pts.size() * 4).value();
  auto counts = Buffer::Create(ctx, kFruitlets * 4).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, LB, ws, *in, *out, *counts).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 0, 16.0 * n * kFruitlets);
  state.counters["Mpts/s_wall"] = benchmark::Counter(1e-6 * n * kFruitlets, benchmark::Counter::kIsIterationInvariantRate);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_voxel_grid, vulkan, &BenchContext)->Arg(6000)->Arg(40000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_voxel_grid, native, &NativeBenchContext)->Arg(6000)->Arg(40000)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_voxel_grid_pcl(benchmark::State& state) {
  const size_t n = size_t(state.range(0));
  auto pts = Fruitlets(n, 0.0003f);
  std::vector<pcl::PointCloud<pcl::PointXYZ>::Ptr> clouds;
  for (int f = 0; f < kFruitlets; ++f) clouds.push_back(Cloud(pts.data() + 4 * n * f, n));
  pcl::PointCloud<pcl::PointXYZ> out;
  for (auto _ : state) {
    for (auto& c : clouds) {
      pcl::VoxelGrid<pcl::PointXYZ> vg;
      vg.setInputCloud(c);
      vg.setLeafSize(0.0005f, 0.0005f, 0.0005f);
      vg.filter(out);
    }
    benchmark::DoNotOptimize(out.size());
  }
  state.counters["Mpts/s_wall"] = benchmark::Counter(1e-6 * n * kFruitlets, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_voxel_grid_pcl)->Arg(6000)->Arg(40000)->Unit(benchmark::kMillisecond)->UseRealTime();

// Radius outlier removal runs on voxel centroids: ~n points per fruitlet after the grid.
static void BM_radius_outlier(benchmark::State& state, ContextFn make_ctx) {
  auto ctx = make_ctx();
  const size_t n = size_t(state.range(0));
  auto pts = Fruitlets(n, 0.0002f);
  auto L = CloudLayout::Build({kFruitlets}, std::vector<uint32_t>(kFruitlets, uint32_t(n)), {});
  auto LB = CloudLayoutBuffers::Upload(ctx, L).value();
  auto op = RadiusOutlier::Create(ctx).value();
  auto in = Buffer::FromHost<float>(ctx, pts).value();
  auto counts = Buffer::FromHost<uint32_t>(ctx, std::vector<uint32_t>(kFruitlets, uint32_t(n))).value();
  auto keep = Buffer::Create(ctx, pts.size()).value();
  auto ws = op.MakeWorkspace(LB).value();
  auto s = Stream::Create(ctx, {.timestamps = !ctx->native()}).value();
  DeviceTimer timer;
  for (auto _ : state) {
    s->Reset().value();
    op.Record(*s, LB, ws, *in, *counts, *keep).value();
    s->Run().value();
    timer.Add(*s);
  }
  timer.Report(state, 0, 16.0 * n * kFruitlets);
  state.counters["Mpts/s_wall"] = benchmark::Counter(1e-6 * n * kFruitlets, benchmark::Counter::kIsIterationInvariantRate);
  LabelBackend(state, *ctx);
}
BENCHMARK_CAPTURE(BM_radius_outlier, vulkan, &BenchContext)->Arg(1000)->Arg(3000)->Arg(9000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_radius_outlier, native, &NativeBenchContext)->Arg(1000)->Arg(3000)->Arg(9000)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_radius_outlier_pcl(benchmark::State& state) {
  const size_t n = size_t(state.range(0));
  auto pts = Fruitlets(n, 0.0002f);
  std::vector<pcl::PointCloud<pcl::PointXYZ>::Ptr> clouds;
  for (int f = 0; f < kFruitlets; ++f) clouds.push_back(Cloud(pts.data() + 4 * n * f, n));
  pcl::Indices idx;
  for (auto _ : state) {
    for (auto& c : clouds) {
      pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
      ror.setInputCloud(c);
      ror.setRadiusSearch(0.002);
      ror.setMinNeighborsInRadius(20);
      ror.filter(idx);
    }
    benchmark::DoNotOptimize(idx.size());
  }
  state.counters["Mpts/s_wall"] = benchmark::Counter(1e-6 * n * kFruitlets, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_radius_outlier_pcl)->Arg(1000)->Arg(3000)->Arg(9000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace pomona::bench
