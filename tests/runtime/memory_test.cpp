// Memory types and the staged (discrete-GPU) path: storage buffers never mapped, every transfer
// through host-visible staging buffers. CI also runs the whole suite with POMONA_STAGED=1.
#include <cstring>

#include "kernels/nn/add.h"
#include "runtime/upload_batch.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

constexpr VkMemoryPropertyFlags kLocal = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
constexpr VkMemoryPropertyFlags kHost = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
constexpr VkMemoryPropertyFlags kCached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;

VkPhysicalDeviceMemoryProperties Table(std::initializer_list<VkMemoryPropertyFlags> types) {
  VkPhysicalDeviceMemoryProperties m{};
  for (auto f : types) m.memoryTypes[m.memoryTypeCount++].propertyFlags = f;
  return m;
}

int Pick(const VkPhysicalDeviceMemoryProperties& m, MemoryUse use, bool staged) {
  const MemoryRequest r = RequestFor(use, staged);
  return PickMemoryType(m, ~0u, r.required, r.preferred, r.avoid);
}

// The spec orders plain DEVICE_LOCAL before DEVICE_LOCAL|HOST_VISIBLE: a discrete GPU's table
// (NVIDIA's shape: VRAM, system memory, cached system memory, the BAR window).
TEST(MemoryTypes, DiscreteGpuStagesThroughHostMemory) {
  const auto m = Table({0, kLocal, kHost, kHost | kCached, kLocal | kHost});
  EXPECT_EQ(Pick(m, MemoryUse::kDevice, true), 1);
  EXPECT_FALSE(RequestFor(MemoryUse::kDevice, true).map);
  EXPECT_EQ(Pick(m, MemoryUse::kUpload, true), 2);
  EXPECT_EQ(Pick(m, MemoryUse::kReadback, true), 3);
  // AMD's shape: the BAR window before cached system memory; readback still lands cached.
  const auto amd = Table({kLocal, kHost, kLocal | kHost, kHost | kCached});
  EXPECT_EQ(Pick(amd, MemoryUse::kUpload, true), 1);
  EXPECT_EQ(Pick(amd, MemoryUse::kReadback, true), 3);
  // No cached type at all: readback takes coherent system memory.
  const auto plain = Table({kLocal, kLocal | kHost, kHost});
  EXPECT_EQ(Pick(plain, MemoryUse::kReadback, true), 2);
  EXPECT_EQ(Pick(plain, MemoryUse::kUpload, true), 2);
}

TEST(MemoryTypes, SharedMemoryDevicesMapStorageBuffers) {
  const auto lavapipe = Table({kLocal | kHost | kCached});
  EXPECT_EQ(Pick(lavapipe, MemoryUse::kDevice, false), 0);
  EXPECT_TRUE(RequestFor(MemoryUse::kDevice, false).map);
  EXPECT_EQ(Pick(lavapipe, MemoryUse::kUpload, true), 0);
  EXPECT_EQ(Pick(lavapipe, MemoryUse::kReadback, true), 0);
  // An integrated GPU with a device-local host-visible type takes it for storage.
  const auto igpu = Table({kLocal, kHost, kLocal | kHost});
  EXPECT_EQ(Pick(igpu, MemoryUse::kDevice, false), 2);
}

class StagedTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ContextOptions o = VulkanOptions();
    o.staged = 1;
    auto r = Context::Create(o);
    ASSERT_TRUE(r.ok()) << r.error();
    ctx = *r;
  }
  void TearDown() override {
    auto msgs = ctx->validation_messages();
    EXPECT_TRUE(msgs.empty()) << msgs.size() << " validation message(s); first: " << (msgs.empty() ? "" : msgs[0]);
  }
  std::shared_ptr<Context> ctx;
};

TEST_F(StagedTest, StorageBuffersAreNeverMappedAndTransfersRoundTrip) {
  ASSERT_TRUE(ctx->staged());
  const uint64_t seed = FreshSeed();
  const auto v = Random(10007, seed);
  auto b = Buffer::Create(ctx, v.size() * 4).value();
  EXPECT_FALSE(b->mapped());
  ASSERT_TRUE(b->Fill(kPoison).ok());
  ASSERT_TRUE(b->Upload(v).ok());
  EXPECT_EQ(Download(*b, v.size()), v) << "seed " << seed;
  // A sub-range at an offset leaves the rest alone.
  const std::vector<float> patch = {1.5f, -2.5f, 3.25f};
  ASSERT_TRUE(b->Upload(patch, 40).ok());
  auto back = Download(*b, v.size());
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(back[i], i >= 10 && i < 13 ? patch[i - 10] : v[i]) << i;
  std::vector<float> mid(3);
  ASSERT_TRUE(b->Download(mid.data(), 12, 40).ok());
  EXPECT_EQ(mid, patch);
}

TEST_F(StagedTest, TransferLargerThanOneStagingChunkGoesInPieces) {
  const uint64_t n = Buffer::kStagingChunk / 4 + 4099;  // a chunk and a ragged tail
  std::vector<uint32_t> v(n);
  for (uint64_t i = 0; i < n; ++i) v[i] = static_cast<uint32_t>(i * 2654435761u);
  auto b = Buffer::Create(ctx, n * 4).value();
  ASSERT_TRUE(b->Upload(v).ok());
  auto back = b->Read<uint32_t>(n).value();
  EXPECT_TRUE(back == v);
}

TEST_F(StagedTest, KernelsRunOnUnmappedBuffers) {
  const uint64_t seed = FreshSeed();
  const size_t n = 4099;
  const auto a = Random(n, seed), c = Random(n, seed + 1);
  auto op = Add::Create(ctx).value();
  auto ba = Upload(ctx, a), bc = Upload(ctx, c);
  auto out = PoisonedBuffer(ctx, n);
  EXPECT_FALSE(out->mapped());
  auto s = Stream::Create(ctx).value();
  op.Record(*s, *ba, *bc, *out, n).value();
  ASSERT_TRUE(s->Run().ok());
  std::vector<float> ref(n);
  for (size_t i = 0; i < n; ++i) ref[i] = a[i] + c[i];
  EXPECT_TRUE(WithinRel(Download(*out, n), ref, 1e-7)) << "seed " << seed;
}

// An open upload batch takes the staged uploads and fills into one submission and one wait; a
// download while it is open, or a buffer released, first runs what it recorded.
TEST_F(StagedTest, UploadBatchIsOneSubmission) {
  const uint64_t seed = FreshSeed();
  std::vector<std::vector<float>> v;
  std::vector<std::unique_ptr<Buffer>> b;
  const uint64_t waits0 = ctx->host_waits();
  {
    UploadBatch batch(ctx);
    for (int i = 0; i < 12; ++i) {
      v.push_back(Random(1000 + 37 * i, seed + i));
      b.push_back(Buffer::Create(ctx, v[i].size() * 4).value());
      ASSERT_TRUE(b[i]->Fill(kPoison).ok());
      ASSERT_TRUE(b[i]->Upload(v[i]).ok());
    }
    EXPECT_EQ(ctx->host_waits(), waits0) << "nothing runs before Finish";
    {  // a buffer released inside the batch: its recorded copy runs first (no validation message)
      auto tmp = Buffer::Create(ctx, 4096).value();
      ASSERT_TRUE(tmp->Upload(Random(1024, seed + 99)).ok());
    }
    const uint64_t waits1 = ctx->host_waits();
    EXPECT_EQ(waits1, waits0 + 1);
    v.push_back(Random(333, seed + 50));
    b.push_back(Buffer::Create(ctx, v.back().size() * 4).value());
    ASSERT_TRUE(b.back()->Upload(v.back()).ok());
    EXPECT_EQ(Download(*b.back(), v.back().size()), v.back()) << "a download sees the batch's uploads";
    ASSERT_TRUE(b[3]->Upload(v[2]).ok());  // recorded after the download's flush
    v[3] = v[2];
    ASSERT_TRUE(batch.Finish().ok());
  }
  for (size_t i = 0; i < b.size(); ++i) EXPECT_EQ(Download(*b[i], v[i].size()), v[i]) << "buffer " << i << ", seed " << seed;
}

// Out of device memory is an error naming the size, never a crash, on both paths.
TEST_F(DeviceTest, AllocationBeyondTheHeapIsAClearError) {
  for (uint64_t bytes : {uint64_t{1} << 44, ctx->caps().device_local_bytes + (uint64_t{1} << 20)}) {
    auto b = Buffer::Create(ctx, bytes);
    ASSERT_FALSE(b.ok()) << bytes;
    EXPECT_NE(b.error().find(std::to_string(bytes) + " bytes"), std::string::npos) << "got: " << b.error();
  }
  auto small = Buffer::Create(ctx, 1024);  // the device is still usable afterwards
  ASSERT_TRUE(small.ok()) << small.error();
  EXPECT_TRUE((*small)->Upload(std::vector<float>(256, 1.f)).ok());
}

}  // namespace
}  // namespace pomona::test
