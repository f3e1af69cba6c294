// Context, buffers, kernels and streams: device choice, capabilities, errors and timestamps.
#include <cstdlib>
#include <limits>

#include "kernels/nn/add.h"
#include "runtime/kernel.h"
#include "runtime/spirv_reflect.h"
#include "runtime/tensor.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

TEST(Context, ListsDevicesAndSelectsOne) {
  auto l = Context::ListDevices();
  ASSERT_TRUE(l.ok()) << l.error();
  ASSERT_FALSE(l->devices.empty());
  EXPECT_LT(l->selected, l->devices.size());
  for (const auto& c : l->devices) {
    EXPECT_FALSE(c.name.empty());
    EXPECT_GT(c.subgroup_size, 0u);
    EXPECT_GT(c.max_storage_buffer_range, 0u);
    EXPECT_GT(c.max_workgroup_invocations, 0u);
  }
}

TEST(Context, PrefersGpusThenNativeCpuThenLavapipe) {
  // The default pick, whatever $POMONA_DEVICE forces for the rest of the suite.
  const char* forced = std::getenv("POMONA_DEVICE");
  const std::string saved = forced ? forced : "";
  ::unsetenv("POMONA_DEVICE");
  auto l = Context::ListDevices().value();
  if (forced) ::setenv("POMONA_DEVICE", saved.c_str(), 1);
  auto rank = [](DeviceType t) {
    switch (t) {
      case DeviceType::kDiscrete: return 5;
      case DeviceType::kIntegrated: return 4;
      case DeviceType::kVirtual: return 3;
      case DeviceType::kNative: return 2;
      case DeviceType::kCpu: return 1;
      default: return 0;
    }
  };
  for (const auto& c : l.devices) EXPECT_LE(rank(c.type), rank(l.devices[l.selected].type));
}

TEST(Context, ForcedDeviceByIndexAndName) {
  auto l = Context::ListDevices().value();
  ContextOptions o;
  o.device = std::to_string(l.devices.size() - 1);
  EXPECT_EQ(Context::ListDevices(o).value().selected, l.devices.size() - 1);
  o.device = l.devices[0].name.substr(0, 4);
  EXPECT_TRUE(Context::ListDevices(o).ok());
  o.device = "no-such-device-anywhere";
  auto bad = Context::ListDevices(o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("no-such-device-anywhere"), std::string::npos);
  EXPECT_EQ(bad.code(), ErrorCode::kNoDevice);
  o.device = "99";
  auto out_of_range = Context::ListDevices(o);
  ASSERT_FALSE(out_of_range.ok());
  EXPECT_EQ(out_of_range.code(), ErrorCode::kNoDevice);
  EXPECT_STREQ(ToString(ErrorCode::kNoDevice), "no device");
}

TEST_F(DeviceTest, UnknownShaderIsAnError) {
  auto k = Kernel::Create(ctx, {"no_such_shader", 1, 0, {}});
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.error().find("no_such_shader"), std::string::npos);
}

TEST_F(DeviceTest, EveryEmbeddedShaderBuildsAPipeline) {
  // Each shader must at least compile into a pipeline with its default constants.
  for (const auto& name : EmbeddedShaderNames()) {
    auto words = EmbeddedShader(name).value();
    EXPECT_GT(words.size(), 5u) << name;
    EXPECT_EQ(words[0], 0x07230203u) << name << " is not SPIR-V";
  }
}

// Every shader's declared interface is readable: bindings and a push block of 32-bit fields.
TEST(ShaderInterface, EveryShaderReflects) {
  for (const auto& name : EmbeddedShaderNames()) {
    auto iface = ReflectShader(EmbeddedShader(name).value());
    ASSERT_TRUE(iface.ok()) << name << ": " << iface.error();
    EXPECT_FALSE(iface->bindings.empty()) << name;
    EXPECT_EQ(iface->push_bytes, 4 * iface->push_fields.size()) << name;
  }
  auto add = ReflectShader(EmbeddedShader("add").value()).value();
  EXPECT_EQ(add.bindings, (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(add.push_bytes, 4u);
  EXPECT_EQ(add.push_fields, (std::vector<std::string>{"n"}));
  // readonly buffers are read, writeonly ones written.
  EXPECT_EQ(add.access, (std::vector<uint8_t>{kAccessRead, kAccessRead, kAccessWrite}));
  auto gemm = ReflectShader(EmbeddedShader("gemm").value()).value();
  EXPECT_EQ(gemm.push_fields, (std::vector<std::string>{"M", "N", "K"}));
  // Sampled texel buffers (the direct schedule's x4 and w4 at bindings 1 and 3) are read only.
  ASSERT_EQ(gemm.bindings.size(), gemm.access.size());
  for (size_t i = 0; i < gemm.bindings.size(); ++i)
    EXPECT_EQ(gemm.access[i], gemm.bindings[i] == 5 ? kAccessWrite : kAccessRead) << "binding " << gemm.bindings[i];
  // A read-write buffer (the sparse convolution's pair-list counts at binding 3, atomics) is both.
  auto pairs = ReflectShader(EmbeddedShader("sparse_conv_pairs").value()).value();
  ASSERT_EQ(pairs.bindings, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(pairs.access[3], kAccessReadWrite);
  EXPECT_EQ(pairs.access[4], kAccessWrite);
  EXPECT_FALSE(ReflectShader(std::vector<uint32_t>{1, 2, 3, 4, 5, 6}).ok());
}

struct TwoFields {
  uint32_t n, m;
  static constexpr const char* kFields = "n m";
};
struct Renamed {
  uint32_t count;
  static constexpr const char* kFields = "count";
};
struct Right {
  uint32_t n;
  static constexpr const char* kFields = "n";
};

// A Push struct that drifted from its shader's block is refused at creation, on every backend.
TEST_F(DeviceTest, PushStructMustMatchTheShader) {
  ForEachBackend([&] {
    auto c = ctx;
    auto size = Kernel::Create(c, KernelSpec::For<TwoFields>("add", 3, {64, 16}));
    ASSERT_FALSE(size.ok());
    EXPECT_NE(size.error().find("push constants are 4 bytes, the op's 8"), std::string::npos) << size.error();
    auto name = Kernel::Create(c, KernelSpec::For<Renamed>("add", 3, {64, 16}));
    ASSERT_FALSE(name.ok());
    EXPECT_NE(name.error().find("fields 'n' in the shader, 'count' in the op"), std::string::npos) << name.error();
    auto few = Kernel::Create(c, KernelSpec::For<Right>("add", 2, {64, 16}));
    ASSERT_FALSE(few.ok());
    EXPECT_NE(few.error().find("uses binding 2"), std::string::npos) << few.error();
    EXPECT_TRUE(Kernel::Create(c, KernelSpec::For<Right>("add", 3, {64, 16})).ok());
  });
}

// Ops of one shape share one pipeline per context (a model's Linear layers): the same spec gives
// the same kernel while one is alive; other constants or another context give another.
TEST_F(DeviceTest, OneSpecIsOnePipeline) {
  ForEachBackend([&] {
    auto a = Kernel::Create(ctx, KernelSpec::For<Right>("add", 3, {64, 16})).value();
    auto b = Kernel::Create(ctx, KernelSpec::For<Right>("add", 3, {64, 16})).value();
    auto c = Kernel::Create(ctx, KernelSpec::For<Right>("add", 3, {64, 8})).value();
    EXPECT_EQ(a.get(), b.get());
    EXPECT_NE(a.get(), c.get());
    EXPECT_EQ(c->spec().constants, (std::vector<uint32_t>{64, 8}));
  });
  auto other = Context::Create({.vulkan = true}).value();
  auto a = Kernel::Create(ctx, KernelSpec::For<Right>("add", 3, {64, 16})).value();
  auto d = Kernel::Create(other, KernelSpec::For<Right>("add", 3, {64, 16})).value();
  EXPECT_NE(a.get(), d.get());
}

TEST_F(DeviceTest, TensorViewsShareTheBuffer) {
  ForEachBackend([&] {
    auto c = ctx;
    std::vector<float> v(6 * 5);
    for (size_t i = 0; i < v.size(); ++i) v[i] = 0.5f * float(i) - 3.f;
    auto t = Tensor::FromHost(c, v, {6, 5}).value();
    EXPECT_EQ(t.ShapeString(), "[6, 5]");
    auto rows = t.Rows(2, 3);
    EXPECT_EQ(rows.shape(), (std::vector<uint64_t>{3, 5}));
    EXPECT_EQ(rows.view().offset, 2u * 5 * 4);
    EXPECT_EQ(rows.view().range, 3u * 5 * 4);
    auto got = rows.Read<float>().value();
    EXPECT_EQ(got, std::vector<float>(v.begin() + 10, v.begin() + 25));
    EXPECT_FALSE(rows.Read<int32_t>().ok());
    EXPECT_FALSE(t.Reshape({7, 5}).ok());
    EXPECT_EQ(t.Reshape({30}).value().numel(), 30u);
    EXPECT_FALSE(Tensor::FromHost(c, v, {4, 4}).ok());
  });
}

TEST_F(DeviceTest, StreamReportsMisuseOnSubmit) {
  auto op = Kernel::Create(ctx, {"add", 3, 4, {64, 16}}).value();
  auto a = PoisonedBuffer(ctx, 16);
  auto s = Stream::Create(ctx).value();
  uint32_t n = 16;
  s->Dispatch(*op, {*a, *a}, n, 1);  // one binding short
  auto st = s->Submit();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("2 bindings given, 3 expected"), std::string::npos) << st.error();
}

TEST_F(DeviceTest, BindingOverTheStorageRangeIsRefused) {
  auto small = SmallRangeContext(1024);
  auto k = Kernel::Create(small, {"add", 3, 4, {64, 16}}).value();
  auto a = Buffer::Create(small, 4096).value();
  auto s = Stream::Create(small).value();
  uint32_t n = 1024;
  s->Dispatch(*k, {*a, *a, *a}, n, 1);
  auto st = s->Submit();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("maxStorageBufferRange"), std::string::npos) << st.error();
}

// Texel bindings (KernelSpec::WithTexel): a format the runtime has no size for is refused at
// creation, a view off the texel alignment at submit; views live until the stream is reset.
TEST_F(DeviceTest, TexelBindingsAreChecked) {
  const std::vector<uint32_t> gemm_constants = {8, 8, 4, 0, 1, 1, 0, 64, 64, 16};
  auto odd = Kernel::Create(ctx, KernelSpec{"gemm", 6, 12, gemm_constants}.WithTexel(3, VK_FORMAT_R8_UNORM));
  ASSERT_FALSE(odd.ok());
  EXPECT_NE(odd.error().find("texel format"), std::string::npos) << odd.error();
  auto k = Kernel::Create(ctx, KernelSpec{"gemm", 6, 12, gemm_constants}
                                   .WithTexel(1, VK_FORMAT_R32G32B32A32_SFLOAT)
                                   .WithTexel(3, VK_FORMAT_R32G32B32A32_SFLOAT)).value();
  auto a = PoisonedBuffer(ctx, 1024);
  const uint32_t mnk[3] = {4, 4, 4};
  auto s = Stream::Create(ctx).value();
  s->Dispatch(*k, {*a, BufferView(*a, 2, 64), *a, *a, *a, *a}, static_cast<const void*>(mnk), 12u, 1u);
  auto st = s->Submit();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("texel binding offset 2 is not aligned"), std::string::npos) << st.error();
  for (int i = 0; i < 3; ++i) {  // re-recorded streams free their views (the validation layer counts leaks)
    ASSERT_TRUE(s->Reset().ok());
    s->Dispatch(*k, {*a, *a, *a, *a, *a, *a}, static_cast<const void*>(mnk), 12u, 1u);
    ASSERT_TRUE(s->Run().ok());
  }
}

TEST_F(DeviceTest, TimestampsGiveEachLabelledDispatch) {
  if (!ctx->caps().timestamps) POMONA_SKIP_LACKING("timestamps");
  auto op = Add::Create(ctx).value();
  const uint64_t n = 1 << 16;
  auto a = Upload(ctx, Random(n, FreshSeed())), out = PoisonedBuffer(ctx, n);
  auto s = Stream::Create(ctx, {.timestamps = true}).value();
  for (int i = 0; i < 3; ++i) op.Record(*s, *a, *a, *out, n).value();
  ASSERT_TRUE(s->Run().ok());
  auto t = s->timings();
  ASSERT_EQ(t.size(), 3u);
  for (const auto& k : t) {
    EXPECT_EQ(k.label, "add");
    EXPECT_GT(k.ms, 0.0);
  }
  ASSERT_TRUE(s->Reset().ok());  // reusable
  op.Record(*s, *a, *a, *out, n).value();
  ASSERT_TRUE(s->Run().ok());
  EXPECT_EQ(s->timings().size(), 1u);
}

// A ranged Fill touches only its words; a buffer handed to Keep outlives every other owner
// until the stream has run (an op replacing scratch while recording relies on it; the
// validation layer reports a destroyed buffer in a submitted command).
TEST_F(DeviceTest, StreamFillsRangesAndKeepsBuffers) {
  ForEachBackend([&] {
    const std::vector<float> v = Random(16, FreshSeed());
    auto kept = std::shared_ptr<Buffer>(Upload(ctx, v));
    auto s = Stream::Create(ctx).value();
    s->Fill(*kept, FloatBits(2.f), 8 * 4);
    s->Keep(kept);
    const Buffer* raw = kept.get();
    kept.reset();
    ASSERT_TRUE(s->Run().ok());
    const auto got = raw->Read<float>(16).value();
    for (int i = 0; i < 16; ++i) EXPECT_EQ(got[i], i < 8 ? 2.f : v[i]) << i;
    ASSERT_TRUE(s->Reset().ok());  // drops the kept buffer
  });
}

// The stream orders a command after earlier ones only where their accesses meet: independent
// dispatches run without a barrier between them; reading what one wrote (RAW), writing what one
// wrote (WAW) or read (WAR) puts one barrier first. Results are right and synchronization
// validation (the fixture) stays silent.
TEST_F(DeviceTest, StreamBarriersOnlyWhereAccessesMeet) {
  if (ctx->native()) return;
  const uint64_t n = 4096;
  auto op = Add::Create(ctx).value();
  const auto a = Random(n, FreshSeed()), b = Random(n, FreshSeed() + 1);
  auto A = Upload(ctx, a), B = Upload(ctx, b);
  auto X = PoisonedBuffer(ctx, n), Y = PoisonedBuffer(ctx, n), Z = PoisonedBuffer(ctx, n);
  auto s = Stream::Create(ctx).value();
  ASSERT_TRUE(op.Record(*s, *A, *B, *X, n).ok());  // X = a + b
  ASSERT_TRUE(op.Record(*s, *A, *A, *Y, n).ok());  // Y = 2a: reads only what X's dispatch read
  EXPECT_EQ(s->counters().barriers, 0u);
  ASSERT_TRUE(op.Record(*s, *X, *Y, *Z, n).ok());  // Z = X + Y: reads both writes (RAW)
  EXPECT_EQ(s->counters().barriers, 1u);
  ASSERT_TRUE(op.Record(*s, *B, *B, *X, n).ok());  // X = 2b: writes what Z's dispatch read (WAR)
  EXPECT_EQ(s->counters().barriers, 2u);
  // Disjoint halves of one buffer: no hazard between them.
  ASSERT_TRUE(op.Record(*s, BufferView(*A).Sub(0, n * 2), BufferView(*B).Sub(0, n * 2), BufferView(*Y).Sub(0, n * 2), n / 2).ok());
  ASSERT_TRUE(op.Record(*s, BufferView(*A).Sub(n * 2, n * 2), BufferView(*B).Sub(n * 2, n * 2), BufferView(*Y).Sub(n * 2, n * 2), n / 2).ok());
  EXPECT_EQ(s->counters().barriers, 2u);  // Y's last writer is behind the last barrier
  s->Fill(*Y, FloatBits(1.f), n * 2);      // WAW on the first half of Y
  EXPECT_EQ(s->counters().barriers, 3u);
  EXPECT_EQ(s->counters().dispatches, 6u);
  EXPECT_EQ(s->counters().fills, 1u);
  ASSERT_TRUE(s->Run().ok());
  std::vector<float> x(n), y(n), z(n);
  for (uint64_t i = 0; i < n; ++i) {
    x[i] = b[i] + b[i];
    y[i] = i < n / 2 ? 1.f : a[i] + b[i];
    z[i] = (a[i] + b[i]) + (a[i] + a[i]);
  }
  EXPECT_TRUE(WithinRel(Download(*X, n), x, 1e-7));
  EXPECT_TRUE(WithinRel(Download(*Y, n), y, 1e-7));
  EXPECT_TRUE(WithinRel(Download(*Z, n), z, 1e-7));
}

// Lanes: four chains of three dependent steps over disjoint quarters of the buffers, recorded
// chain after chain and issued step by step: one barrier per step (two), not one per step and
// chain (eight); every chain's result is its own, on every backend; a misuse is reported.
TEST_F(DeviceTest, StreamLanesShareEachStepsBarrier) {
  ForEachBackend([&] {
    const uint64_t n = 4096, q = n / 4;
    auto op = Add::Create(ctx).value();
    const auto a = Random(n, FreshSeed()), b = Random(n, FreshSeed() + 1);
    auto A = Upload(ctx, a), B = Upload(ctx, b);
    auto X = PoisonedBuffer(ctx, n), Y = PoisonedBuffer(ctx, n);
    auto s = Stream::Create(ctx).value();
    auto part = [&](Buffer& buf, uint64_t l) { return BufferView(buf).Sub(l * q * 4, q * 4); };
    s->BeginLanes();
    for (uint64_t l = 0; l < 4; ++l) {
      s->NextLane();
      ASSERT_TRUE(op.Record(*s, part(*A, l), part(*B, l), part(*X, l), q).ok());  // X = a + b
      ASSERT_TRUE(op.Record(*s, part(*X, l), part(*A, l), part(*Y, l), q).ok());  // Y = X + a
      ASSERT_TRUE(op.Record(*s, part(*Y, l), part(*Y, l), part(*X, l), q).ok());  // X = 2Y
    }
    EXPECT_EQ(s->counters().dispatches, 0u) << "nothing is issued before EndLanes";
    s->EndLanes();
    EXPECT_EQ(s->counters().dispatches, 12u);
    if (!ctx->native()) EXPECT_EQ(s->counters().barriers, 2u);
    ASSERT_TRUE(s->Run().ok());
    std::vector<float> x(n), y(n);
    for (uint64_t i = 0; i < n; ++i) y[i] = (a[i] + b[i]) + a[i], x[i] = y[i] + y[i];
    EXPECT_TRUE(WithinRel(Download(*X, n), x, 1e-7));
    EXPECT_TRUE(WithinRel(Download(*Y, n), y, 1e-7));
    ASSERT_TRUE(s->Reset().ok());
    s->BeginLanes();
    s->Upload(a.data(), 16, *X);
    s->EndLanes();
    const Status st = s->Run();
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.error().find("inside lanes"), std::string::npos) << st.error();
    if (ctx->native()) return;  // host tasks carry no ranges to check
    // Two lanes through one scratch buffer: interleaved, the second would overwrite the first's.
    ASSERT_TRUE(s->Reset().ok());
    s->BeginLanes();
    for (uint64_t l = 0; l < 2; ++l) {
      s->NextLane();
      ASSERT_TRUE(op.Record(*s, part(*A, l), part(*B, l), part(*X, 0), q).ok());
      ASSERT_TRUE(op.Record(*s, part(*X, 0), part(*A, l), part(*Y, l), q).ok());
    }
    s->EndLanes();
    const Status shared = s->Run();
    ASSERT_FALSE(shared.ok());
    EXPECT_NE(shared.error().find("not independent"), std::string::npos) << shared.error();
  });
}

// Many lanes (the native backend runs them at once, each pool thread taking whole lanes, once
// there are at least twice as many lanes as threads): every lane's steps still in its order.
TEST_F(DeviceTest, StreamLanesKeepTheirOrderWhenRunAtOnce) {
  ForEachBackend([&] {
    const uint64_t lanes = 64, q = 256, n = lanes * q;
    auto op = Add::Create(ctx).value();
    const auto a = Random(n, FreshSeed()), b = Random(n, FreshSeed() + 1);
    auto A = Upload(ctx, a), B = Upload(ctx, b);
    auto X = PoisonedBuffer(ctx, n), Y = PoisonedBuffer(ctx, n);
    auto s = Stream::Create(ctx, {.timestamps = true}).value();
    auto part = [&](Buffer& buf, uint64_t l) { return BufferView(buf).Sub(l * q * 4, q * 4); };
    s->BeginLanes();
    for (uint64_t l = 0; l < lanes; ++l) {
      s->NextLane();
      ASSERT_TRUE(op.Record(*s, part(*A, l), part(*B, l), part(*X, l), q).ok());  // X = a + b
      ASSERT_TRUE(op.Record(*s, part(*X, l), part(*A, l), part(*Y, l), q).ok());  // Y = X + a
      ASSERT_TRUE(op.Record(*s, part(*Y, l), part(*Y, l), part(*X, l), q).ok());  // X = 2Y
    }
    s->EndLanes();
    ASSERT_TRUE(s->Run().ok());
    std::vector<float> x(n), y(n);
    for (uint64_t i = 0; i < n; ++i) y[i] = (a[i] + b[i]) + a[i], x[i] = y[i] + y[i];
    EXPECT_TRUE(WithinRel(Download(*X, n), x, 1e-7));
    EXPECT_TRUE(WithinRel(Download(*Y, n), y, 1e-7));
    if (ctx->caps().timestamps) EXPECT_EQ(s->timings().size(), 3 * lanes) << "a time for every step of every lane";
  });
}

// Transfers recorded in the stream: inputs uploaded, a dispatch on them, the output read back,
// all in one submit; the staging area grows past its first block and is reused after Reset.
TEST_F(DeviceTest, StreamUploadsAndDownloadsInOneSubmit) {
  ForEachBackend([&] {
    auto op = Add::Create(ctx).value();
    auto s = Stream::Create(ctx).value();
    for (uint64_t n : {uint64_t{1000}, uint64_t{600000}}) {  // 2.4 MB: past a 1 MiB block
      const auto a = Random(n, FreshSeed()), b = Random(n, FreshSeed() + 7);
      auto A = PoisonedBuffer(ctx, n), B = PoisonedBuffer(ctx, n), Z = PoisonedBuffer(ctx, n);
      std::vector<float> z(n, std::numeric_limits<float>::quiet_NaN()), ref(n);
      s->Upload(a.data(), n * 4, *A);
      s->Upload(b.data(), n * 4, *B);
      ASSERT_TRUE(op.Record(*s, *A, *B, *Z, n).ok());
      s->Download(*Z, 0, n * 4, z.data());
      EXPECT_EQ(s->counters().staged_bytes, 3 * n * 4);
      ASSERT_TRUE(s->Run().ok());
      Add::Reference(a.data(), b.data(), ref.data(), n);
      EXPECT_TRUE(WithinRel(z, ref, 1e-7)) << "n " << n;
      ASSERT_TRUE(s->Reset().ok());
    }
    s->Upload(nullptr, 0, *PoisonedBuffer(ctx, 4));  // nothing to move
    std::vector<float> big(8);
    auto small = PoisonedBuffer(ctx, 4);
    s->Upload(big.data(), 32, *small);  // overruns: the stream says so at Submit
    auto st = s->Run();
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.error().find("overruns"), std::string::npos) << st.error();
  });
}

TEST_F(DeviceTest, BufferRoundTripAndBoundsChecks) {
  auto b = Buffer::Create(ctx, 64).value();
  std::vector<float> v = Random(16, FreshSeed());
  ASSERT_TRUE(b->Upload(v).ok());
  EXPECT_EQ(b->Read<float>(16).value(), v);
  EXPECT_FALSE(b->Upload(v, 4).ok());  // overruns by 4 bytes
  EXPECT_FALSE(b->Read<float>(17).ok());
}

}  // namespace
}  // namespace pomona::test
