// Shared benchmark helpers: one context per backend per process, random data, and counters that
// report both wall-clock rates and device-timestamp rates beside each other.
//
// Every per-op bench is one body taking the context, registered once per backend beside its
// peer, so that e.g. --benchmark_filter=add shows BM_add/vulkan, BM_add/native and the peer:
//   BENCHMARK_CAPTURE(BM_add, vulkan, &BenchContext);
//   BENCHMARK_CAPTURE(BM_add, native, &NativeBenchContext);
#pragma once
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include "runtime/context.h"
#include "runtime/stream.h"
#include "runtime/thread_pool.h"

namespace pomona::bench {

// One context per process for each backend; a bench that cannot make it stops the binary.
inline std::shared_ptr<Context> MakeBenchContext(const ContextOptions& o) {
  auto r = Context::Create(o);
  if (!r.ok()) {
    std::fprintf(stderr, "pomona-bench: %s\n", r.error().c_str());
    std::exit(2);
  }
  return r.value();
}

// The Vulkan device (the shaders' side of every bench); POMONA_DEVICE picks another.
inline std::shared_ptr<Context> BenchContext() {
  static std::shared_ptr<Context> ctx = MakeBenchContext({.vulkan = true});
  return ctx;
}

// The native CPU backend ("cpu-native") on every core: threads = 0 reads $POMONA_THREADS, then
// the machine's core count (tests/harness.cpp's NativeContext() pins 2 instead).
inline std::shared_ptr<Context> NativeBenchContext() {
  static std::shared_ptr<Context> ctx = MakeBenchContext({.device = Context::kNativeName});
  return ctx;
}

// The native backend in fp32 throughout, beside NativeBenchContext's bf16 tiles on AMX CPUs
// (ContextOptions::bf16; elsewhere both are fp32).
inline std::shared_ptr<Context> NativeFp32BenchContext() {
  static std::shared_ptr<Context> ctx = MakeBenchContext({.device = Context::kNativeName, .bf16 = 0});
  return ctx;
}

// The native backend's thread count: threaded peers (Eigen, OpenCV) are set to the same.
inline int NativeBenchThreads() { return static_cast<int>(NativeBenchContext()->pool().size()); }

// What a per-op bench body takes: &BenchContext or &NativeBenchContext.
using ContextFn = std::shared_ptr<Context> (*)();

// Labels the run with the backend ("llvmpipe ...", "cpu-native (N threads)").
inline void LabelBackend(benchmark::State& state, const Context& ctx) {
  state.SetLabel(ctx.caps().name + (ctx.bf16() ? " bf16" : ""));
  if (ctx.native()) state.counters["threads"] = ctx.pool().size();
}

inline std::vector<float> RandomVec(size_t n, uint64_t seed, float lo = -1.f, float hi = 1.f) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

// Sums the device time of every labelled dispatch per iteration. On the native backend a
// stream's "timestamps" are the host clock around each task (runtime/stream.cpp), not a device
// counter, so there it reports the wall-clock counters only.
struct DeviceTimer {
  double total_ms = 0;
  int iters = 0;
  bool native = false;
  void Add(const Stream& s) {
    ++iters;
    if (s.native()) {
      native = true;
      return;
    }
    for (const auto& t : s.timings()) total_ms += t.ms;
  }
  // flops/bytes: work per iteration (0 to skip that counter).
  void Report(benchmark::State& state, double flops, double bytes) const {
    using C = benchmark::Counter;
    if (!native && iters && total_ms > 0) {
      const double per_iter_s = total_ms * 1e-3 / iters;
      state.counters["device_ms"] = total_ms / iters;
      if (flops > 0) state.counters["GFLOP/s_device"] = flops / per_iter_s * 1e-9;
      if (bytes > 0) state.counters["GB/s_device"] = bytes / per_iter_s * 1e-9;
    }
    if (flops > 0) state.counters["GFLOP/s_wall"] = C(flops * 1e-9, C::kIsIterationInvariantRate);
    if (bytes > 0) state.counters["GB/s_wall"] = C(bytes * 1e-9, C::kIsIterationInvariantRate);
  }
};

}  // namespace pomona::bench
