#include "kernels/sparse/sparse_conv.h"

#include "kernels/sparse/downsample.h"
#include "kernels/sparse/kernel_map.h"
#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

namespace {
struct ConvCase {
  uint32_t K, stride, s_in, cin, cout;
};

// Runs the device conv (kernel map + gather-GEMM, output coordinates by Downsample when
// strided) and returns output coordinates and features.
void RunDevice(const std::shared_ptr<Context>& ctx, const ConvCase& c, const std::vector<Coord>& in,
               const std::vector<float>& x, const std::vector<float>& W, const std::vector<float>& b,
               std::vector<Coord>& out_c, std::vector<float>& out_f, SparseConvTile tile, bool relu) {
  auto hash = CoordHash::Create(ctx).value();
  auto din = UploadVec(ctx, in), dx = UploadVec(ctx, x);
  auto counts = Counts(ctx, {uint32_t(in.size())});
  auto table = Buffer::Create(ctx, HashCapacity(in.size()) * 4).value();
  auto otable = Buffer::Create(ctx, HashCapacity(in.size()) * 4).value();
  auto oc = Buffer::Create(ctx, in.size() * 16).value();
  auto status = CoordHash::CreateStatus(ctx).value();
  auto map = KernelMap::Create(ctx, c.K).value();
  auto nbr = Buffer::Create(ctx, in.size() * map.volume() * 4).value();
  auto conv = SparseConv::Create(ctx, c.cin, c.cout, map.volume(), relu, tile).value();
  ASSERT_TRUE(conv.SetWeights(W, b).ok());
  auto out = PoisonedBuffer(ctx, in.size() * c.cout);
  auto s = Stream::Create(ctx).value();
  hash.RecordInsert(*s, *din, *counts, 0, *table, *status, in.size()).value();
  const SparseLevel in_level{din.get(), table.get(), counts.get(), 0, in.size(), int32_t(c.s_in)};
  SparseLevel out_level = in_level;
  std::unique_ptr<Downsample> down;
  if (c.stride == 2) {
    down = std::make_unique<Downsample>(Downsample::Create(ctx, in.size()).value());
    out_level = {oc.get(), otable.get(), counts.get(), 1, in.size(), int32_t(c.s_in * 2)};
    down->Record(*s, in_level, out_level, *status).value();
  }
  map.Record(*s, out_level, in_level, *nbr).value();
  conv.Record(*s, *dx, *nbr, out_level, *out).value();
  ASSERT_TRUE(s->Run().ok());
  ASSERT_TRUE(CoordHash::CheckStatus(*status).ok());
  const uint32_t n = ReadVec<uint32_t>(*counts, 2)[out_level.slot];
  out_c = ReadVec<Coord>(*out_level.coords, n);
  out_f = Download(*out, uint64_t{n} * c.cout);
}
// One case's fresh random inputs run on `ctx`, with the CPU reference's kernel map on the
// output coordinates the device chose.
struct ConvRun {
  uint64_t seed;
  uint32_t kv;
  std::vector<Coord> in, oc;
  std::vector<float> x, W, b, of;
  std::vector<uint32_t> nbr;
  bool relu = false;
  std::vector<float> Reference(const ConvCase& c, const std::vector<float>& xs, const std::vector<float>& Ws) const {
    std::vector<float> ref;
    SparseConv::Reference(xs, nbr, oc.size(), Ws, b, c.cin, c.cout, kv, relu, ref);
    return ref;
  }
};

void RunCase(const std::shared_ptr<Context>& ctx, const ConvCase& c, ConvRun& r, SparseConvTile tile = {},
             bool relu = false) {
  r.seed = FreshSeed();
  r.relu = relu;
  r.in = RandomCoords(3000, 6, 10 * c.s_in, c.s_in, r.seed);
  r.kv = c.K * c.K * c.K;
  r.x = Random(r.in.size() * c.cin, r.seed + 1);
  r.W = Random(uint64_t{r.kv} * c.cin * c.cout, r.seed + 2, -0.2f, 0.2f);
  r.b = Random(c.cout, r.seed + 3);
  RunDevice(ctx, c, r.in, r.x, r.W, r.b, r.oc, r.of, tile, relu);
  if (::testing::Test::HasFatalFailure()) return;
  r.nbr = KernelMap::Reference(r.oc, r.in, c.K, int32_t(c.s_in));
}
}  // namespace

class SparseConvTest : public DeviceTest, public ::testing::WithParamInterface<ConvCase> {};

TEST_P(SparseConvTest, MatchesReferenceAndTorch) {
  ForEachBackend([&] {
    const ConvCase c = GetParam();
    ConvRun r;
    RunCase(ctx, c, r);
    if (HasFatalFailure()) return;
    const auto &in = r.in, &oc = r.oc;
    const auto &x = r.x, &W = r.W, &b = r.b, &of = r.of;
    const uint64_t seed = r.seed;
    EXPECT_TRUE(WithinRel(of, r.Reference(c, x, W), 1e-5)) << "seed " << seed;  // on the same coordinates

    // PyTorch (tools/train/sparse.py) on the same inputs: same output coordinate set, same rows.
    if (!TorchAvailable()) return RecordProperty("torch_peer", "absent");
    const std::string dir = RunTorch("conv",
                                     {{"coords", {in.data(), in.size() * 16}},
                                      {"feats", {x.data(), x.size() * 4}},
                                      {"weight", {W.data(), W.size() * 4}},
                                      {"bias", {b.data(), b.size() * 4}}},
                                     std::to_string(c.K) + " " + std::to_string(c.stride == 2 ? 2 : 1) + " " +
                                         std::to_string(c.s_in) + " " + std::to_string(c.cin) + " " +
                                         std::to_string(c.cout));
    auto tc = ReadRaw<Coord>(dir + "/out_coords");
    auto tf = ReadRaw<float>(dir + "/out_feats");
    ASSERT_EQ(tc.size(), oc.size());
    std::map<Coord, size_t> row;
    for (size_t i = 0; i < oc.size(); ++i) row[oc[i]] = i;
    std::vector<float> mine(tf.size());
    for (size_t i = 0; i < tc.size(); ++i) {
      auto it = row.find(tc[i]);
      ASSERT_NE(it, row.end()) << "torch output voxel missing on the device";
      std::copy_n(&of[it->second * c.cout], c.cout, &mine[i * c.cout]);
    }
    EXPECT_TRUE(WithinRel(mine, tf, 1e-5)) << "seed " << seed;
    std::filesystem::remove_all(dir);
  });
}

// Every Vulkan schedule (fused; offsets and gather, a dispatch per kernel offset over its pair
// list whose last pass adds the bias and the ReLU) with the ReLU, whichever the device would pick;
// and each schedule's multiply-add count over the map: at least the useful ones, at most a
// whole tile more per list (and the centre's pass over every row).
TEST_P(SparseConvTest, EveryScheduleMatchesReference) {
  if (ctx->native()) GTEST_SKIP() << "the schedules are the Vulkan shaders'";
  const ConvCase c = GetParam();
  for (const auto sched : {SparseConvSchedule::kFused, SparseConvSchedule::kOffsets, SparseConvSchedule::kGather}) {
    ConvRun r;
    SparseConvTile tile;
    tile.schedule = sched;
    RunCase(ctx, c, r, tile, true);
    if (HasFatalFailure()) return;
    EXPECT_TRUE(WithinRel(r.of, r.Reference(c, r.x, r.W), 1e-5)) << ScheduleName(sched) << ", seed " << r.seed;
    auto op = SparseConv::Create(ctx, c.cin, c.cout, r.kv, true, tile).value();
    EXPECT_EQ(op.schedule(), sched);
    const SparseConvMacs m = op.CountMacs(r.nbr, r.oc.size());
    uint64_t present = 0;
    for (uint32_t v : r.nbr) present += v != kEmpty;
    EXPECT_EQ(m.useful, present * c.cin * c.cout);
    EXPECT_GE(m.executed, m.useful);
    if (sched != SparseConvSchedule::kFused)
      EXPECT_LE(m.executed, m.useful + (r.kv * 32 + r.oc.size()) * uint64_t{c.cin} * c.cout) << ScheduleName(sched);
  }
}

// Devices with small texel buffers run sparse_conv_storage and sparse_conv_offset_storage:
// the same results.
TEST_P(SparseConvTest, StorageReadsMatchReference) {
  auto storage = StorageReadsContext();
  ASSERT_FALSE(storage->texel_reads(4));
  const ConvCase c = GetParam();
  for (const auto sched : {SparseConvSchedule::kFused, SparseConvSchedule::kOffsets}) {
    ConvRun r;
    SparseConvTile tile;
    tile.schedule = sched;
    RunCase(storage, c, r, tile, sched == SparseConvSchedule::kOffsets);
    if (HasFatalFailure()) return;
    EXPECT_TRUE(WithinRel(r.of, r.Reference(c, r.x, r.W), 1e-5)) << ScheduleName(sched) << ", seed " << r.seed;
  }
  EXPECT_TRUE(storage->validation_messages().empty());
}

// bf16 (native backend on CPUs with AMX tiles or AVX512-BF16, layers of 32 input channels or
// more; bf16_gemm_test checks each path on its own): exact against the
// reference on bf16-rounded inputs up to fp32 summation order (1e-6), and within bf16's stated
// 5e-3 of the fp32 reference (~2e-3 seen).
TEST_P(SparseConvTest, Bf16TilesMatchReferenceOnRoundedInputs) {
  const auto bf16 = NativeBf16Context();
  if (!bf16) POMONA_SKIP_LACKING("bf16 products: AMX-BF16 or AVX512-BF16 (this CPU)");
  const ConvCase c = GetParam();
  ConvRun r;
  RunCase(bf16, c, r);
  if (HasFatalFailure()) return;
  const auto ref = r.Reference(c, r.x, r.W);
  if (c.cin < 32) {  // below one tile's depth the layer stays fp32 (kernels/sparse/sparse_conv_native.cpp)
    EXPECT_TRUE(WithinRel(r.of, ref, 1e-5)) << "seed " << r.seed;
    return;
  }
  EXPECT_TRUE(WithinRel(r.of, r.Reference(c, RoundToBf16(r.x), RoundToBf16(r.W)), 1e-6)) << "seed " << r.seed;
  EXPECT_TRUE(WithinRel(r.of, ref, 5e-3)) << "seed " << r.seed;
}

INSTANTIATE_TEST_SUITE_P(Cases, SparseConvTest,
                         ::testing::Values(ConvCase{3, 1, 1, 1, 16}, ConvCase{3, 1, 2, 32, 32},
                                           ConvCase{2, 2, 1, 16, 32}, ConvCase{2, 2, 8, 128, 256},
                                           // 1 and 2 channel groups per invocation
                                           ConvCase{3, 1, 1, 8, 4}, ConvCase{2, 2, 1, 4, 8}));

}  // namespace pomona::test
