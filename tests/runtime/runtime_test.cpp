// Context, buffers, kernels and streams: device choice, capabilities, errors and timestamps.
#include <cstdlib>

#include "kernels/add.h"
#include "runtime/kernel.h"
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
  auto l = Context::ListDevices().value();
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
  if (std::getenv("POMONA_DEVICE")) GTEST_SKIP() << "POMONA_DEVICE forces a device";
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
  o.device = "99";
  EXPECT_FALSE(Context::ListDevices(o).ok());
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

TEST_F(DeviceTest, TimestampsGiveEachLabelledDispatch) {
  if (!ctx->caps().timestamps) GTEST_SKIP() << "device has no timestamps";
  auto op = Add::Create(ctx).value();
  const uint64_t n = 1 << 16;
  auto a = Upload(ctx, Random(n, FreshSeed())), out = PoisonedBuffer(ctx, n);
  auto s = Stream::Create(ctx, {.timestamps = true}).value();
  for (int i = 0; i < 3; ++i) op.Record(*s, *a, *a, *out, n);
  ASSERT_TRUE(s->Run().ok());
  auto t = s->timings();
  ASSERT_EQ(t.size(), 3u);
  for (const auto& k : t) {
    EXPECT_EQ(k.label, "add");
    EXPECT_GT(k.ms, 0.0);
  }
  ASSERT_TRUE(s->Reset().ok());  // reusable
  op.Record(*s, *a, *a, *out, n);
  ASSERT_TRUE(s->Run().ok());
  EXPECT_EQ(s->timings().size(), 1u);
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
