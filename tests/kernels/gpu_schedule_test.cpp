// The GPU schedules are the ones that run where the context takes GPU schedules (a GPU-type
// device, or POMONA_SCHEDULE=gpu on lavapipe): each op's timestamp label names its schedule,
// and the results match the plain references. Every op test also runs under both schedules
// (DeviceTest::ForEachBackend); this checks the choice itself.
#include <algorithm>
#include <random>

#include "kernels/nn/gemm.h"
#include "kernels/nn/layernorm.h"
#include "kernels/sparse/sparse_conv.h"
#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {
namespace {

std::shared_ptr<Context> GpuScheduleContext() {
  return SharedContext()->gpu_schedule() ? SharedContext() : OtherScheduleContext();
}

std::vector<std::string> Labels(const Stream& s) {
  std::vector<std::string> v;
  for (const auto& t : s.timings()) v.push_back(t.label);
  return v;
}

bool Has(const std::vector<std::string>& v, const std::string& label) {
  return std::find(v.begin(), v.end(), label) != v.end();
}

TEST_F(DeviceTest, GpuSchedulesAreTheOnesThatRun) {
  auto gpu = GpuScheduleContext();
  ASSERT_TRUE(gpu->gpu_schedule());
  if (!gpu->caps().timestamps) POMONA_SKIP_LACKING("timestamp queries on the compute queue");
  const uint64_t seed = FreshSeed();
  auto s = Stream::Create(gpu, {.timestamps = true}).value();

  // The transformer's linear layer: the tiled GEMM.
  const uint64_t M = 100;
  const uint32_t N = 64, K = 48;
  auto x = Random(M * K, seed), w = Random(uint64_t{N} * K, seed + 1), b = Random(N, seed + 2);
  auto gemm = Gemm::Create(gpu, N, K).value();
  EXPECT_TRUE(gemm.tiled());
  auto dx = Upload(gpu, x), dw = Upload(gpu, gemm.PackWeights(w)), db = Upload(gpu, b), dy = PoisonedBuffer(gpu, M * N);
  BufferView bias(*db);
  gemm.Record(*s, *dx, *dw, &bias, *dy, M).value();

  // layernorm: a workgroup per row.
  const uint32_t D = 256;
  auto lx = Random(M * D, seed + 3, 2.f, 5.f), lg = Random(D, seed + 4, 0.5f, 1.5f), lb = Random(D, seed + 5);
  auto ln = LayerNorm::Create(gpu, D).value();
  auto dlx = Upload(gpu, lx), dlg = Upload(gpu, lg), dlb = Upload(gpu, lb), dly = PoisonedBuffer(gpu, M * D);
  ln.Record(*s, *dlx, *dlg, *dlb, *dly, M).value();

  // A sparse convolution over a random map with 30 % of the neighbours: the gather schedule.
  const uint32_t rows = 500, kv = 27, cin = 32, cout = 64;
  std::mt19937_64 rng(seed + 6);
  std::vector<uint32_t> nbr(uint64_t{rows} * kv);
  for (uint32_t o = 0; o < rows; ++o)
    for (uint32_t k = 0; k < kv; ++k)
      nbr[o * kv + k] = k == kv / 2 ? o : rng() % 10 < 3 ? uint32_t(rng() % rows) : kEmpty;
  auto cx = Random(uint64_t{rows} * cin, seed + 7), cw = Random(uint64_t{kv} * cin * cout, seed + 8, -0.2f, 0.2f),
       cb = Random(cout, seed + 9);
  auto conv = SparseConv::Create(gpu, cin, cout, kv, true).value();
  EXPECT_EQ(conv.schedule(), SparseConvSchedule::kGather);
  conv.SetWeights(cw, cb).value();
  auto dcx = Upload(gpu, cx), dnbr = UploadVec(gpu, nbr), counts = Counts(gpu, {rows});
  auto dco = PoisonedBuffer(gpu, uint64_t{rows} * cout);
  conv.Record(*s, *dcx, *dnbr, SparseLevel{nullptr, nullptr, counts.get(), 0, rows}, *dco).value();
  ASSERT_TRUE(s->Run().ok());

  const auto labels = Labels(*s);
  EXPECT_TRUE(Has(labels, "gemm_tiled"));
  EXPECT_TRUE(Has(labels, "layernorm_rows"));
  EXPECT_TRUE(Has(labels, "sparse_conv_gather_32x64k27"));
  std::vector<float> ref(M * N), lref(M * D), cref;
  Gemm::Reference(x.data(), w.data(), b.data(), ref.data(), M, N, K, Activation::kNone);
  LayerNorm::Reference(lx.data(), lg.data(), lb.data(), lref.data(), M, D);
  SparseConv::Reference(cx, nbr, rows, cw, cb, cin, cout, kv, true, cref);
  EXPECT_TRUE(WithinRel(Download(*dy, M * N), ref, 1e-5)) << "seed " << seed;
  EXPECT_TRUE(WithinRel(Download(*dly, M * D), lref, 1e-5)) << "seed " << seed;
  EXPECT_TRUE(WithinRel(Download(*dco, uint64_t{rows} * cout), cref, 1e-5)) << "seed " << seed;
}

}  // namespace
}  // namespace pomona::test
