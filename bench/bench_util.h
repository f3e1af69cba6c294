// Shared benchmark helpers: one device context per process, random data, and counters that
// report both wall-clock rates and device-timestamp rates beside each other.
#pragma once
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

#include "runtime/context.h"
#include "runtime/stream.h"

namespace pomona::bench {

// The Vulkan device (the shaders' side of every bench); POMONA_DEVICE picks another.
inline std::shared_ptr<Context> BenchContext() {
  static std::shared_ptr<Context> ctx = [] {
    ContextOptions o;
    o.vulkan = true;
    auto r = Context::Create(o);
    if (!r.ok()) {
      std::fprintf(stderr, "pomona_bench: %s\n", r.error().c_str());
      std::exit(2);
    }
    return r.value();
  }();
  return ctx;
}

inline std::vector<float> RandomVec(size_t n, uint64_t seed, float lo = -1.f, float hi = 1.f) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

// Sums the device time of every labelled dispatch per iteration.
struct DeviceTimer {
  double total_ms = 0;
  int iters = 0;
  void Add(const Stream& s) {
    for (const auto& t : s.timings()) total_ms += t.ms;
    ++iters;
  }
  // flops/bytes: work per iteration (0 to skip that counter).
  void Report(benchmark::State& state, double flops, double bytes) const {
    using C = benchmark::Counter;
    if (iters && total_ms > 0) {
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
