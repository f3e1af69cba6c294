#include "kernels/nn/gemm.h"

#include "tests/harness.h"

namespace pomona::test {
namespace {

struct GemmCase {
  uint64_t M;
  uint32_t N, K;
  Activation act;
  bool bias;
  GemmSchedule schedule;
};

const char* Name(GemmSchedule s) {
  switch (s) {
    case GemmSchedule::kDirect: return "direct";
    case GemmSchedule::kTiled: return "tiled";
    case GemmSchedule::kOuter: return "outer";
    case GemmSchedule::kCoop: return "coop";
    default: return "by device";
  }
}

void PrintTo(const GemmCase& c, std::ostream* os) {
  *os << c.M << "x" << c.N << "x" << c.K << " act" << static_cast<int>(c.act) << (c.bias ? " bias" : "")
      << " " << Name(c.schedule);
}

// bf16: the layer asks for bf16 products (GemmOptions::bf16); `rounded`: the reference takes x
// and W rounded to bf16 as the tiles do.
double RunGemm(const std::shared_ptr<Context>& ctx, const GemmCase& c, uint64_t seed, uint32_t* dispatches = nullptr,
               float x_range = 1.f, bool bf16 = false, bool rounded = false) {
  auto x = Random(c.M * c.K, seed, -x_range, x_range), w = Random(uint64_t{c.N} * c.K, seed + 1), b = Random(c.N, seed + 2);
  std::vector<float> ref(c.M * c.N);
  const auto rx = rounded ? RoundToBf16(x) : x, rw = rounded ? RoundToBf16(w) : w;
  Gemm::Reference(rx.data(), rw.data(), c.bias ? b.data() : nullptr, ref.data(), c.M, c.N, c.K, c.act);
  GemmOptions o;
  o.act = c.act;
  o.bias = c.bias;
  o.schedule = c.schedule;
  o.bf16 = bf16;
  auto op = Gemm::Create(ctx, c.N, c.K, o);
  EXPECT_TRUE(op.ok()) << (op.ok() ? "" : op.error());
  if (!op.ok()) return INFINITY;
  op->PackTiles(w);
  EXPECT_EQ(op->bf16(), bf16 && ctx->native() && ctx->bf16() && c.K >= 32);
  auto dx = Upload(ctx, x), dw = Upload(ctx, op->PackWeights(w)), db = Upload(ctx, b), dy = PoisonedBuffer(ctx, c.M * c.N);
  auto s = Stream::Create(ctx).value();
  BufferView bv(*db);
  op->Record(*s, *dx, *dw, c.bias ? &bv : nullptr, *dy, c.M).value();
  auto st = s->Run();
  EXPECT_TRUE(st.ok()) << (st.ok() ? "" : st.error());
  if (dispatches) *dispatches = s->dispatches();
  return RelError(Download(*dy, c.M * c.N), ref);
}

// The fp32 schedules (the coop one has its own test below).
constexpr GemmSchedule kSchedules[] = {GemmSchedule::kDirect, GemmSchedule::kTiled, GemmSchedule::kOuter};

class GemmTest : public DeviceTest, public ::testing::WithParamInterface<GemmCase> {};

// Tolerance 1e-5 relative (the norm over Y): each output is a K-term fp32 dot product whose
// summation order differs between schedules and Eigen; with random signs the rounding errors
// add like a random walk, ~sqrt(K) * 2^-24 relative to the terms' norm: under 2e-6 for K = 512;
// GELU's tanh (clamped, driver-built) adds a few ulps. 1e-5 leaves a factor of 5.
TEST_P(GemmTest, MatchesEigen) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    EXPECT_TRUE(ErrorWithin(RunGemm(ctx, GetParam(), seed), 1e-5)) << "seed " << seed;
  });
}

std::vector<GemmCase> Cases() {
  std::vector<GemmCase> v;
  const Activation acts[] = {Activation::kNone, Activation::kRelu, Activation::kGelu};
  int i = 0;
  for (auto sched : kSchedules) {
    // Shapes of the matcher, and sizes that are no multiple of any tile or of 4.
    for (auto [M, N, K] : std::vector<std::tuple<uint64_t, uint32_t, uint32_t>>{
             {1, 1, 1}, {7, 5, 3}, {13, 257, 255}, {96, 256, 256}, {65, 512, 256}, {33, 256, 512},
             {200, 12, 256}, {129, 1, 256}, {64, 256, 12}, {1000, 31, 17}}) {
      v.push_back({M, N, K, acts[i % 3], i % 4 != 3, sched});
      ++i;
    }
  }
  return v;
}

INSTANTIATE_TEST_SUITE_P(Shapes, GemmTest, ::testing::ValuesIn(Cases()));

// RecordAdd (y += x W^T + b, the residual connection) on the native backend, fp32 and bf16
// (the register tiles, or Sgemm on CPUs without AVX-512), with and without bias, onto fresh
// random y; other backends refuse it with one line.
TEST_F(DeviceTest, GemmAddsIntoItsOutput) {
  ForEachBackend([&] {
    for (const bool bf16 : {false, true})
      for (const bool bias : {true, false})
        for (auto [M, N, K] : std::vector<std::tuple<uint64_t, uint32_t, uint32_t>>{{1, 16, 32}, {97, 256, 256}, {130, 40, 64}}) {
          const uint64_t seed = FreshSeed();
          auto x = Random(M * K, seed), w = Random(uint64_t{N} * K, seed + 1), b = Random(N, seed + 2), y0 = Random(M * N, seed + 3);
          auto op = Gemm::Create(ctx, N, K, {.bias = bias, .bf16 = bf16}).value();
          op.PackTiles(w);
          const auto rx = op.bf16() ? RoundToBf16(x) : x, rw = op.bf16() ? RoundToBf16(w) : w;
          std::vector<float> ref(M * N);
          Gemm::Reference(rx.data(), rw.data(), bias ? b.data() : nullptr, ref.data(), M, N, K, Activation::kNone);
          for (uint64_t i = 0; i < ref.size(); ++i) ref[i] += y0[i];
          auto dx = Upload(ctx, x), dw = Upload(ctx, op.PackWeights(w)), db = Upload(ctx, b), dy = Upload(ctx, y0);
          auto s = Stream::Create(ctx).value();
          BufferView bv(*db);
          const Status st = op.RecordAdd(*s, *dx, *dw, bias ? &bv : nullptr, *dy, M);
          if (!ctx->native()) {
            ASSERT_FALSE(st.ok());
            EXPECT_NE(st.error().find("native"), std::string::npos) << st.error();
            return;
          }
          ASSERT_TRUE(st.ok()) << st.error();
          ASSERT_TRUE(s->Run().ok());
          EXPECT_TRUE(ErrorWithin(RelError(Download(*dy, M * N), ref), op.bf16() ? 1e-6 : 1e-5))
              << M << "x" << N << "x" << K << (bf16 ? " bf16" : "") << (bias ? " bias" : "") << ", seed " << seed;
        }
  });
}

TEST_F(DeviceTest, GemmSplitsRowsAcrossBindings) {
  // A 16 KiB binding cap splits 300 rows of K=100 (400 B each) into several dispatches.
  auto small = SmallRangeContext(16 * 1024);
  for (auto sched : kSchedules) {
    uint32_t dispatches = 0;
    EXPECT_TRUE(ErrorWithin(RunGemm(small, {300, 24, 100, Activation::kRelu, true, sched}, FreshSeed(), &dispatches), 1e-5));
    EXPECT_GE(dispatches, 8u);
    // K = 3: 512-row chunks (Y bounds them), the last one row of 12 bytes, under one texel.
    EXPECT_TRUE(ErrorWithin(RunGemm(small, {4097, 8, 3, Activation::kNone, true, sched}, FreshSeed(), &dispatches), 1e-5));
    EXPECT_GE(dispatches, 9u);
  }
  EXPECT_TRUE(small->validation_messages().empty());
}

// Devices with small texel buffers run gemm_storage: the same results.
TEST_F(DeviceTest, GemmStorageReads) {
  auto storage = StorageReadsContext();
  ASSERT_FALSE(storage->texel_reads(16));
  for (auto sched : {GemmSchedule::kDirect, GemmSchedule::kTiled})
    for (uint32_t K : {256u, 17u})
      EXPECT_TRUE(ErrorWithin(RunGemm(storage, {70, 40, K, Activation::kRelu, true, sched}, FreshSeed()), 1e-5))
          << "K " << K << " " << Name(sched);
  EXPECT_TRUE(storage->validation_messages().empty());
}

TEST_F(DeviceTest, GemmBeyondMaxStorageBufferRange) {
  // X of 140000 x 256 floats is 143 MB, over lavapipe's 128 MiB binding limit.
  const uint64_t M = 140000;
  const uint32_t K = 256;
  // A device that binds more (desktop GPUs: 4 GiB) is given lavapipe's limit through the test hook.
  const auto c = M * K * 4 <= ctx->storage_range() ? SmallRangeContext(128ull << 20) : ctx;
  uint32_t dispatches = 0;
  EXPECT_TRUE(ErrorWithin(RunGemm(c, {M, 8, K, Activation::kNone, true, GemmSchedule::kByDevice}, FreshSeed(), &dispatches), 1e-5));
  EXPECT_GE(dispatches, 2u);
}

// GELU of sums in the hundreds (tanh's argument ~1e6): +-x and 0 as the host's, never NaN (a
// driver's tanh made of exponentials overflows there; the shader clamps its argument).
TEST_F(DeviceTest, GemmGeluOfLargeSums) {
  ForEachBackend([&] {
    for (auto sched : kSchedules) {
      const uint64_t seed = FreshSeed();
      EXPECT_TRUE(ErrorWithin(RunGemm(ctx, {67, 40, 64, Activation::kGelu, true, sched}, seed, nullptr, 300.f), 1e-5))
          << "seed " << seed << " " << Name(sched);
    }
  });
}

// bf16 layers (the transformer's branch outputs and feed-forward layers, on the native backend
// with AMX tiles or AVX512-BF16): against the reference on bf16-rounded inputs up to fp32
// summation order and the vector GELU (1e-5), and within bf16's stated 5e-3 of the fp32
// reference (~2e-3 seen). Below one tile's depth (K < 32) the layer stays fp32.
TEST_F(DeviceTest, GemmBf16MatchesReferenceOnRoundedInputs) {
  const auto bf16 = NativeBf16Context();
  if (!bf16) POMONA_SKIP_LACKING("bf16 products: AMX-BF16 or AVX512-BF16 (this CPU)");
  int i = 0;
  for (auto [M, N, K] : std::vector<std::tuple<uint64_t, uint32_t, uint32_t>>{
           {96, 256, 256}, {65, 512, 256}, {33, 256, 512}, {7, 12, 40}, {200, 31, 33}, {70, 40, 17}}) {
    const GemmCase c{M, N, K, i % 3 == 0 ? Activation::kGelu : i % 3 == 1 ? Activation::kNone : Activation::kRelu,
                     i % 4 != 3, GemmSchedule::kByDevice};
    ++i;
    const uint64_t seed = FreshSeed();
    if (K < 32) {
      EXPECT_TRUE(ErrorWithin(RunGemm(bf16, c, seed, nullptr, 1.f, true), 1e-5)) << "seed " << seed;
      continue;
    }
    EXPECT_TRUE(ErrorWithin(RunGemm(bf16, c, seed, nullptr, 1.f, true, true), 1e-5)) << "seed " << seed;
    EXPECT_TRUE(ErrorWithin(RunGemm(bf16, c, seed, nullptr, 1.f, true), 5e-3)) << "seed " << seed;
  }
  // Without the layer's request, the same context's Gemm stays fp32.
  EXPECT_TRUE(ErrorWithin(RunGemm(bf16, {96, 256, 256, Activation::kGelu, true, GemmSchedule::kByDevice}, FreshSeed()), 1e-5));
}

// Cooperative matrices (tensor cores) where the device has them: fp16 inputs (11 significant
// bits: each rounded by up to 2^-11 relative) and fp32 sums. A product of two rounded factors is
// off by up to ~1e-3 relative; over K random-signed terms the errors add like a random walk as
// the sum does, so ||Y - ref|| / ||ref|| stays near 5e-4: 2e-3 is the bound. Edges (M, N, K no
// multiple of 16 or 64) and the activations as the fp32 schedules.
TEST_F(DeviceTest, GemmCoopMatchesEigenToFp16) {
  if (!ctx->caps().coop_matrix) POMONA_SKIP_LACKING("VK_NV_cooperative_matrix (16x16x16 fp16 into fp32)");
  const Activation acts[] = {Activation::kNone, Activation::kRelu, Activation::kGelu};
  int i = 0;
  for (auto [M, N, K] : std::vector<std::tuple<uint64_t, uint32_t, uint32_t>>{
           {1, 1, 1}, {13, 257, 255}, {96, 256, 256}, {65, 512, 256}, {200, 12, 256}, {1000, 31, 17}}) {
    const uint64_t seed = FreshSeed();
    EXPECT_TRUE(ErrorWithin(RunGemm(ctx, {M, N, K, acts[i % 3], i % 2 == 0, GemmSchedule::kCoop}, seed), 2e-3))
        << M << "x" << N << "x" << K << " seed " << seed;
    ++i;
  }
}

TEST_F(DeviceTest, GemmCoopRefusedWithoutCooperativeMatrices) {
  GemmOptions o;
  o.schedule = GemmSchedule::kCoop;
  for (const auto& c : {ctx, NativeContext()})
    if (!c->caps().coop_matrix) EXPECT_FALSE(Gemm::Create(c, 64, 64, o).ok());
}

TEST_F(DeviceTest, GemmRejectsBadShape) {
  EXPECT_FALSE(Gemm::Create(ctx, 0, 4).ok());
  EXPECT_FALSE(Gemm::Create(ctx, 4, 0).ok());
}

}  // namespace
}  // namespace pomona::test
