// The shared test harness (ncnn style): one device context per test binary with the
// validation layer on, fresh random inputs, poisoned outputs, relative-error comparison,
// and the real-data locator that skips cleanly when ../shared/data is absent.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/stream.h"

namespace pomona::test {

// The same Vulkan device with the other launch schedules (runtime/schedule.h): the GPU ones where
// the shared context has the CPU-driver ones (lavapipe in CI), and the reverse on a GPU.
std::shared_ptr<Context> OtherScheduleContext();

// Options that pick the best Vulkan device (the shader side of every op test), unless
// $POMONA_DEVICE names another.
ContextOptions VulkanOptions();

// The process-wide Vulkan context (created on first use; validation per $POMONA_VALIDATION).
std::shared_ptr<Context> SharedContext();

// The native CPU backend (2 threads whatever the machine, so thread splits are exercised).
std::shared_ptr<Context> NativeContext();

// The native backend with bf16 tiles on (ContextOptions::bf16), or null where the CPU has none.
std::shared_ptr<Context> NativeBf16Context();

// x rounded to bf16 (nearest even) and back: the inputs a bf16 kernel really multiplies.
std::vector<float> RoundToBf16(std::vector<float> x);

// A second context whose storage range is capped, so buffer splitting runs on small data.
std::shared_ptr<Context> SmallRangeContext(uint64_t range_bytes);
// A Vulkan context whose texel buffers are too small for ops' texel reads (a 65536-texel
// device's path): gemm and sparse_conv take their storage-buffer shaders.
std::shared_ptr<Context> StorageReadsContext();

// Fixture for tests that touch the device: fails the test on any validation message.
class DeviceTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;
  // Runs `body` once per backend with `ctx` set to it: the Vulkan device (lavapipe in CI) with
  // its device type's schedules, the same device with the other schedules (OtherScheduleContext),
  // then the native CPU backend. Every op test with a native implementation goes through here.
  // other_schedules = false leaves the second pass out (whole-model tests, whose GPU schedules on
  // a CPU driver MatcherMatchesShippedGolden covers).
  void ForEachBackend(const std::function<void()>& body, bool other_schedules = true);
  std::shared_ptr<Context> ctx;
};

// A fresh seed per call site run (time-based unless POMONA_TEST_SEED is set); printed on failure.
uint64_t FreshSeed();
std::vector<float> Random(size_t n, uint64_t seed, float lo = -1.f, float hi = 1.f);

// NaN bit pattern written into outputs before a kernel runs: any element the kernel fails to
// write stays NaN and makes RelError NaN, which fails every comparison.
constexpr uint32_t kPoison = 0x7fc0dead;
std::unique_ptr<Buffer> PoisonedBuffer(const std::shared_ptr<Context>& ctx, size_t floats);
std::unique_ptr<Buffer> Upload(const std::shared_ptr<Context>& ctx, const std::vector<float>& v);
std::vector<float> Download(const Buffer& b, size_t floats);

// ||out - ref|| / ||ref|| (NaN if any element of out is NaN).
double RelError(const std::vector<float>& out, const std::vector<float>& ref);

// RelError(out, ref) < tol as a gtest assertion that names both numbers. Every call appends
// "test<TAB>error<TAB>tolerance" to $POMONA_MARGIN_LOG when set, so tools/margin-sweep.sh can
// show how close each tolerance comes to being hit over many seeds.
::testing::AssertionResult WithinRel(const std::vector<float>& out, const std::vector<float>& ref, double tol);
// The same for an error computed elsewhere (e.g. by a helper that returns RelError).
::testing::AssertionResult ErrorWithin(double err, double tol);

// ../shared/data (or $POMONA_DATA) if present.
std::optional<std::string> DataDir();
// The folders above the test binary's, nearest first (at most `levels`).
std::vector<std::filesystem::path> Ancestors(int levels);
// The source tree (tools/train, the PyTorch peers' scripts): $POMONA_SOURCE_DIR, else the nearest
// folder above the test binary that holds it; absent where the binaries travel alone (a pack).
std::optional<std::string> SourceDir();
// $POMONA_REQUIRE_PEERS (ctest sets it): a peer (PyTorch) that cannot run fails the test
// instead of leaving its comparison out.
bool PeersRequired();

// Tests that drive the CLI: a shell command's exit status, and a whole file's bytes.
int Sh(const std::string& cmd);
std::string Slurp(const std::string& path);

}  // namespace pomona::test

// Skip a test the device (or CPU) cannot run, naming the capability it lacks: the only skips
// tools/gpu-check.sh accepts from a packed test (GoogleTest's JSON report holds no skip message,
// so the capability is also a property of the test, "lacks_capability").
#define POMONA_SKIP_LACKING(what)                                           \
  do {                                                                      \
    ::testing::Test::RecordProperty("lacks_capability", std::string(what)); \
    GTEST_SKIP() << "lacks capability: " << (what);                         \
  } while (0)

// Skip the test with a clear message when the real data folder is absent.
#define POMONA_REQUIRE_DATA(var, sub)                                                  \
  auto var##_opt = ::pomona::test::DataDir();                                          \
  if (!var##_opt) GTEST_SKIP() << "../shared/data is absent: skipping real-data test"; \
  const std::string var = *var##_opt + "/" + (sub)
