#include "kernels/sparse/conv_transpose.h"

#include "tests/harness.h"
#include "tests/kernels/sparse_test_util.h"

namespace pomona::test {

TEST_F(DeviceTest, ConvTransposeMatchesReferenceAndTorch) {
  ForEachBackend([&] {
    const uint64_t seed = FreshSeed();
    const uint32_t cin = 64, cout = 32;
    const int32_t s_in = 4;
    auto in = RandomCoords(1500, 5, 20 * s_in, s_in, seed);
    auto x = Random(in.size() * cin, seed + 1);
    auto W = Random(8ull * cin * cout, seed + 2, -0.2f, 0.2f);
    auto b = Random(cout, seed + 3);
    auto op = ConvTranspose::Create(ctx, cin, cout, true).value();
    ASSERT_TRUE(op.SetWeights(W, b).ok());
    auto din = UploadVec(ctx, in), dx = UploadVec(ctx, x);
    auto counts = Counts(ctx, {uint32_t(in.size())});
    auto out = PoisonedBuffer(ctx, in.size() * 8 * cout);
    auto oc = Buffer::Create(ctx, in.size() * 8 * 16).value();
    auto s = Stream::Create(ctx).value();
    const SparseLevel parents{din.get(), nullptr, counts.get(), 0, in.size(), s_in};
    op.Record(*s, *dx, parents, SparseLevel{oc.get(), nullptr, counts.get(), 2, in.size() * 8, s_in / 2}, *out).value();
    ASSERT_TRUE(s->Run().ok());
    ASSERT_EQ(ReadVec<uint32_t>(*counts, 3)[2], in.size() * 8);
    std::vector<float> rf;
    std::vector<Coord> rc;
    ConvTranspose::Reference(x, in, s_in / 2, W, b, cin, cout, true, rf, rc);
    auto of = Download(*out, rf.size());
    auto gc = ReadVec<Coord>(*oc, rc.size());
    EXPECT_EQ(gc, rc);
    EXPECT_TRUE(WithinRel(of, rf, 1e-5)) << "seed " << seed;

    if (!TorchAvailable()) return RecordProperty("torch_peer", "absent");
    const std::string dir = RunTorch("convtr",
                                     {{"coords", {in.data(), in.size() * 16}},
                                      {"feats", {x.data(), x.size() * 4}},
                                      {"weight", {W.data(), W.size() * 4}},
                                      {"bias", {b.data(), b.size() * 4}}},
                                     std::to_string(s_in) + " " + std::to_string(cin) + " " + std::to_string(cout));
    auto tc = ReadRaw<Coord>(dir + "/out_coords");
    auto tf = ReadRaw<float>(dir + "/out_feats");  // before ReLU (the model applies it after)
    ASSERT_EQ(tc.size(), gc.size());
    std::map<Coord, size_t> row;
    for (size_t i = 0; i < gc.size(); ++i) row[gc[i]] = i;
    std::vector<float> mine(tf.size());
    for (auto& v : tf) v = std::max(v, 0.f);
    for (size_t i = 0; i < tc.size(); ++i) {
      auto it = row.find(tc[i]);
      ASSERT_NE(it, row.end());
      std::copy_n(&of[it->second * cout], cout, &mine[i * cout]);
    }
    EXPECT_TRUE(WithinRel(mine, tf, 1e-5)) << "seed " << seed;
    std::filesystem::remove_all(dir);
  });
}

}  // namespace pomona::test
