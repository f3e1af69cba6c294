// The matcher against the shipped fruitlet model's golden pairs (PyTorch's outputs, exported with
// the model) on every backend, the model card's parsing and where models are found. Part of the
// lean core's tests: it travels in tools/gpu-check.sh's pack with the fruitlet model.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <unistd.h>

#include "pipeline/matcher/host_assignment.h"
#include "pomona/matcher.h"
#include "pipeline/matcher/model_path.h"
#include "runtime/weights.h"
#include "tests/harness.h"
#include "tests/matcher/golden.h"

namespace pomona::test {

TEST_F(DeviceTest, MatcherMatchesShippedGolden) {
  ForEachBackend([&] {
    // The GPU schedules on a CPU driver (lavapipe runs shared memory and barriers as loops over
    // the invocations: the gathered sparse convolution ~30x slower than its own schedules) check
    // the first quarter of the pairs; on a GPU they are the device's own and check every pair.
    const bool slow = !ctx->native() && ctx->gpu_schedule() && ctx->caps().type == DeviceType::kCpu;
    CheckShippedGoldens([&](const std::string& model, const std::string& golden) {
      CheckParity(ctx, model, golden, 1e-4, 2, slow ? ReadGolden(golden).G / 4 : 0);
    });
  });
}

// The native backend's bf16 sparse convolutions (CPUs with AMX tiles or AVX512-BF16) keep every
// shipped model's golden pairs within 1e-3 and their matches identical.
TEST_F(DeviceTest, MatcherMatchesShippedGoldenInBf16) {
  const auto bf16 = NativeBf16Context();
  if (!bf16) POMONA_SKIP_LACKING("bf16 products: AMX-BF16 or AVX512-BF16 (this CPU)");
  CheckShippedGoldens(
      [&](const std::string& model, const std::string& golden) { CheckParity(bf16, model, golden, 1e-3, 32); });
}

// Every model file in models/ (the shared shape encoder file aside) loads and checks out
// against its config, ablations included (they have no golden file).
TEST_F(DeviceTest, MatcherLoadsEveryShippedModel) {
  const std::string models = ShippedModelsDir();
  ASSERT_FALSE(models.empty()) << FindModelFile("pomona_assoc.safetensors").error();
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(models)) {
    const std::string p = e.path().string();
    if (e.path().extension() != ".safetensors" || p.find(".golden.") != std::string::npos) continue;
    auto w = Weights::Open(p);
    ASSERT_TRUE(w.ok()) << w.error();
    if (!(*w)->metadata().count("model_card")) continue;  // the shared encoder file
    auto m = Matcher::Load(ctx, p);
    ASSERT_TRUE(m.ok()) << m.error();
    ++n;
  }
  EXPECT_GT(n, 0);
}

// A model that takes its encoder from the shared file, copied alone, fails naming both files.
TEST_F(DeviceTest, MatcherNamesMissingSharedEncoder) {
  const auto found = FindModelFile("pomona_assoc.safetensors");
  ASSERT_TRUE(found.ok()) << found.error();
  const std::string src = *found;
  auto w = Weights::Open(src);
  ASSERT_TRUE(w.ok()) << w.error();
  if ((*w)->shape_encoder_path().empty()) GTEST_SKIP() << "the shipped model holds its own encoder";
  const auto dir = std::filesystem::temp_directory_path() / ("pomona_lone_model_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string lone = (dir / "pomona_assoc.safetensors").string();
  std::filesystem::copy_file(src, lone, std::filesystem::copy_options::overwrite_existing);
  auto m = Matcher::Load(ctx, lone);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find(lone), std::string::npos) << m.error();
  EXPECT_NE(m.error().find((dir / std::filesystem::path((*w)->shape_encoder_path()).filename()).string()),
            std::string::npos) << m.error();
  EXPECT_EQ(m.error().find('\n'), std::string::npos) << m.error();
  std::filesystem::remove_all(dir);
}

// Scans default to the plant model, stereo captures to the fruitlet one; an ablation names its
// own. The files are looked for in $POMONA_MODELS first (a scratch folder here).
TEST(ModelPath, ScansDefaultToThePlantModel) {
  const auto saved = [](const char* k) { const char* v = std::getenv(k); return v ? std::optional<std::string>(v) : std::nullopt; };
  const auto model = saved("POMONA_MODEL"), models = saved("POMONA_MODELS");
  ::unsetenv("POMONA_MODEL");
  const auto dir = std::filesystem::temp_directory_path() / ("pomona_model_path_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  for (const char* f : {"pomona_assoc.safetensors", "pomona_plants.safetensors", "pomona_assoc_no-pos.safetensors"})
    std::ofstream(dir / f) << "x";
  ::setenv("POMONA_MODELS", dir.c_str(), 1);
  const auto name = [](bool scans, const std::string& ablation) {
    auto r = ResolveModelPath("", ablation, scans);
    return r.ok() ? std::filesystem::path(*r).filename().string() : r.error();
  };
  EXPECT_EQ(name(true, ""), "pomona_plants.safetensors");
  EXPECT_EQ(name(false, ""), "pomona_assoc.safetensors");
  EXPECT_EQ(name(true, "no-pos"), "pomona_assoc_no-pos.safetensors");
  EXPECT_EQ(*ResolveModelPath("given.safetensors", "", true), "given.safetensors");
  // A missing one is one line naming every folder looked in, POMONA_MODELS first.
  auto missing = ResolveModelPath("", "no-such", false);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find(dir.string()), std::string::npos) << missing.error();
  EXPECT_EQ(missing.error().find('\n'), std::string::npos) << missing.error();
  std::filesystem::remove_all(dir);
  if (model) ::setenv("POMONA_MODEL", model->c_str(), 1);
  if (models) ::setenv("POMONA_MODELS", models->c_str(), 1);
  else ::unsetenv("POMONA_MODELS");
}


// The model card's assignment rule: "optimal" matches are the Hungarian assignment of the
// pair's own log assignment (valid block), kept above the threshold; "mutual" is the default.
TEST(MatcherCard, ReadsTheAssignmentRule) {
  auto mutual = ConfigFromModelCard(R"({"threshold": 0.2, "config": {}})");
  ASSERT_TRUE(mutual.ok()) << mutual.error();
  EXPECT_FALSE(mutual->optimal_assignment);
  auto optimal = ConfigFromModelCard(R"({"config": {"assignment": "optimal"}})");
  ASSERT_TRUE(optimal.ok()) << optimal.error();
  EXPECT_TRUE(optimal->optimal_assignment);
  auto bad = ConfigFromModelCard(R"({"config": {"assignment": "greedy"}})");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("assignment greedy"), std::string::npos) << bad.error();
}

// A field of the wrong type is a bad card with one line naming it, not an exception.
TEST(MatcherCard, RefusesFieldsOfTheWrongType) {
  for (const char* bad : {R"({"config": {"d_model": "wide"}})", R"({"config": {"encoder_channels": [16, "x"]}})",
                          R"({"config": {"use_pos": 3}})", R"({"config": {"pos_mode": 2}})"}) {
    auto r = ConfigFromModelCard(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.error().rfind("model card: ", 0), 0u) << r.error();
    EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
  }
}

// config.view_rotations_deg: absent is one view; a list of angles is read; anything else fails
// naming the key.
TEST(MatcherCard, ReadsTheViews) {
  auto none = ConfigFromModelCard(R"({"config": {}})");
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_TRUE(none->view_rotations_deg.empty());
  auto three = ConfigFromModelCard(R"({"config": {"view_rotations_deg": [-10, 0, 7.5]}})");
  ASSERT_TRUE(three.ok()) << three.error();
  EXPECT_EQ(three->view_rotations_deg, (std::vector<double>{-10.0, 0.0, 7.5}));
  for (const char* bad : {R"({"config": {"view_rotations_deg": []}})", R"({"config": {"view_rotations_deg": 10}})",
                          R"({"config": {"view_rotations_deg": [0, "ten"]}})"}) {
    auto r = ConfigFromModelCard(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.error().find("view_rotations_deg"), std::string::npos) << r.error();
  }
}

// The host's mutual argmax (what a model with views runs on its mean) gives the device's
// matches and scores from the same log assignment: the fruitlet model on its golden pairs.
TEST_F(DeviceTest, HostMutualMatchesAreTheDevices) {
  const auto found = FindModelFile("pomona_assoc.safetensors"), found_golden = FindModelFile("pomona_assoc.golden.safetensors");
  ASSERT_TRUE(found.ok() && found_golden.ok()) << (found.ok() ? found_golden.error() : found.error());
  const std::string model = *found, golden = *found_golden;
  const Golden g = ReadGolden(golden);
  ForEachBackend([&] {
    auto m = Matcher::Load(ctx, model);
    ASSERT_TRUE(m.ok()) << m.error();
    ASSERT_FALSE((*m)->config().optimal_assignment);
    MatcherRunOptions o;
    o.log_assign = true;
    auto r = (*m)->Run(g.pairs, o);
    ASSERT_TRUE(r.ok()) << r.error();
    size_t matched = 0;
    for (size_t p = 0; p < r->size(); ++p) {
      PairMatches host = (*r)[p];
      std::fill(host.m0.begin(), host.m0.end(), 7);  // poisoned
      std::fill(host.scores0.begin(), host.scores0.end(), -1.f);
      MutualMatches(host, g.T, (*m)->config().threshold);
      EXPECT_EQ(host.m0, (*r)[p].m0) << "pair " << p;
      EXPECT_EQ(host.m1, (*r)[p].m1) << "pair " << p;
      for (size_t i = 0; i < host.m0.size(); ++i) {
        EXPECT_NEAR(host.scores0[i], (*r)[p].scores0[i], 1e-5f) << "pair " << p << " A " << i;
        matched += host.m0[i] >= 0;
      }
    }
    EXPECT_GT(matched, 0u);
  }, /*other_schedules=*/false);  // the matcher under the other schedules: MatcherMatchesShippedGolden
}

}  // namespace pomona::test

namespace pomona::test {

namespace {
// The golden pairs with every cloud's points rotated by k: other clouds to the cache (new
// entries, new descriptor rows), the same fruitlets to the model up to summation order.
std::vector<ClusterPair> RotatedPoints(const std::vector<ClusterPair>& pairs, size_t k) {
  std::vector<ClusterPair> out(pairs);
  for (auto& q : out)
    for (auto* side : {&q.a, &q.b})
      for (Cloud& c : *side) std::rotate(c.begin(), c.begin() + k % c.size(), c.end());
  return out;
}
}  // namespace

// The shape descriptors stay on the device between runs: the cache's tensor grows (its rows
// copied over in the stream) while earlier fruitlets stay reusable, and a run with more
// fruitlets than the cache holds goes in slices. Every result stays the golden one.
TEST_F(DeviceTest, MatcherCachesDescriptorsOnTheDevice) {
  const auto shipped = ShippedFruitletModel();
  if (!shipped.ok()) POMONA_SKIP_LACKING(shipped.error());
  const std::string* model = &shipped->first;
  const Golden& g = shipped->second;
  ForEachBackend([&] {
    auto m = Matcher::Load(ctx, *model);
    ASSERT_TRUE(m.ok()) << m.error();
    MatcherRunOptions o;
    o.log_assign = true;
    auto check = [&](const std::vector<ClusterPair>& pairs, const char* what) {
      auto r = (*m)->Run(pairs, o);
      ASSERT_TRUE(r.ok()) << what << ": " << r.error();
      ASSERT_EQ(r->size() % g.G, 0u);
      for (size_t c = 0; c < r->size() / g.G; ++c) {
        std::vector<float> la;
        for (uint32_t p = 0; p < g.G; ++p) la.insert(la.end(), (*r)[c * g.G + p].log_assign.begin(), (*r)[c * g.G + p].log_assign.end());
        EXPECT_TRUE(WithinRel(la, g.log_assign, 1e-4)) << what << ", copy " << c;
      }
    };
    check(g.pairs, "first run");  // 40 distinct fruitlets: the cache's first 256 rows
    const uint64_t encoded = (*m)->stats().fruitlets_encoded;
    ASSERT_GT(encoded * 8, 256u) << "too few fruitlets to grow the cache";
    std::vector<ClusterPair> many;
    for (size_t k = 1; k <= 7; ++k) {  // 280 new fruitlets: the rows grow to 512
      const auto r = RotatedPoints(g.pairs, k);
      many.insert(many.end(), r.begin(), r.end());
    }
    check(many, "rotated points");
    EXPECT_EQ((*m)->stats().fruitlets_encoded, 8 * encoded);
    check(g.pairs, "after growing");  // every fruitlet from the rows copied over
    EXPECT_EQ((*m)->stats().fruitlets_encoded, 8 * encoded);
    // A cache of 2 pairs' fruitlets: 24 pairs go as 12 slices of 2, each slice encoding afresh.
    (*m)->SetCacheCapacity(2 * 2 * (*m)->config().max_tokens);
    std::vector<ClusterPair> copies;
    for (int c = 0; c < 6; ++c) copies.insert(copies.end(), g.pairs.begin(), g.pairs.end());
    check(copies, "slices");
  }, /*other_schedules=*/false);
}

}  // namespace pomona::test

namespace pomona::test {

// Pairs by reference (ClusterPairRef) give what the same pairs by value give, bit for bit,
// where one cloud object is in many pairs (as a batch's captures are), and encode each distinct
// fruitlet once.
TEST_F(DeviceTest, MatcherRunsPairsByReference) {
  const auto shipped = ShippedFruitletModel();
  if (!shipped.ok()) POMONA_SKIP_LACKING(shipped.error());
  const std::string* model = &shipped->first;
  const Golden& g = shipped->second;
  // Every golden pair's A against every pair's B: each side's clouds in G pairs.
  std::vector<ClusterPair> by_value;
  std::vector<ClusterPairRef> by_ref;
  for (const auto& a : g.pairs)
    for (const auto& b : g.pairs) {
      by_value.push_back({a.a, b.b});
      ClusterPairRef r;
      for (const Cloud& c : a.a) r.a.push_back(&c);
      for (const Cloud& c : b.b) r.b.push_back(&c);
      by_ref.push_back(std::move(r));
    }
  ForEachBackend([&] {
    MatcherRunOptions o;
    o.log_assign = true;
    auto m1 = Matcher::Load(ctx, *model), m2 = Matcher::Load(ctx, *model);
    ASSERT_TRUE(m1.ok() && m2.ok());
    auto v = (*m1)->Run(by_value, o);
    auto r = (*m2)->Run(by_ref, o);
    ASSERT_TRUE(v.ok()) << v.error();
    ASSERT_TRUE(r.ok()) << r.error();
    ASSERT_EQ(v->size(), r->size());
    for (size_t p = 0; p < v->size(); ++p) {
      EXPECT_EQ((*v)[p].m0, (*r)[p].m0) << "pair " << p;
      EXPECT_EQ((*v)[p].m1, (*r)[p].m1) << "pair " << p;
      EXPECT_EQ((*v)[p].scores0, (*r)[p].scores0) << "pair " << p;
      EXPECT_EQ((*v)[p].log_assign, (*r)[p].log_assign) << "pair " << p;
    }
    EXPECT_EQ((*m1)->stats().fruitlets_encoded, (*m2)->stats().fruitlets_encoded);
    EXPECT_EQ((*m2)->stats().pairs, by_ref.size());
  }, /*other_schedules=*/false);
}

}  // namespace pomona::test

namespace pomona::test {

// Chunks of one cloud each (the native backend runs them on every pool thread at once, each
// thread's ops inline) give the descriptors one chunk of every cloud gives: bit for bit on the
// native backend, where each row's sums run in the same order either way.
TEST_F(DeviceTest, EncoderChunksGiveTheSameDescriptors) {
  const auto shipped = ShippedFruitletModel();
  if (!shipped.ok()) POMONA_SKIP_LACKING(shipped.error());
  const std::string* model = &shipped->first;
  const Golden& g = shipped->second;
  ForEachBackend([&] {
    auto m = Matcher::Load(ctx, *model);
    ASSERT_TRUE(m.ok()) << m.error();
    MatcherRunOptions one, each;
    one.chunk_points = uint64_t{1} << 30;
    each.chunk_points = 1;
    auto a = (*m)->ShapeDescriptors(g.clouds, one), b = (*m)->ShapeDescriptors(g.clouds, each);
    ASSERT_TRUE(a.ok()) << a.error();
    ASSERT_TRUE(b.ok()) << b.error();
    EXPECT_TRUE(WithinRel(*b, *a, 1e-6));
    if (ctx->native()) EXPECT_EQ(*b, *a);
    EXPECT_TRUE(WithinRel(*a, g.desc, 1e-4));
  }, /*other_schedules=*/false);
}

}  // namespace pomona::test

namespace pomona::test {

// Chunks of one pair each (the native backend runs a wave's chunks at once, one pool thread a
// chunk, its ops inline) give the log assignments one chunk of every pair gives: bit for bit on
// the native backend.
TEST_F(DeviceTest, TransformerChunksGiveTheSameAssignments) {
  const auto shipped = ShippedFruitletModel();
  if (!shipped.ok()) POMONA_SKIP_LACKING(shipped.error());
  const std::string* model = &shipped->first;
  const Golden& g = shipped->second;
  ForEachBackend([&] {
    auto m = Matcher::Load(ctx, *model);
    ASSERT_TRUE(m.ok()) << m.error();
    MatcherRunOptions one, each;
    one.log_assign = each.log_assign = true;
    one.chunk_pairs = 512;
    each.chunk_pairs = 1;
    auto a = (*m)->Run(g.pairs, one), b = (*m)->Run(g.pairs, each);
    ASSERT_TRUE(a.ok()) << a.error();
    ASSERT_TRUE(b.ok()) << b.error();
    ASSERT_EQ(a->size(), b->size());
    for (size_t p = 0; p < a->size(); ++p) {
      EXPECT_TRUE(WithinRel((*b)[p].log_assign, (*a)[p].log_assign, 1e-5)) << "pair " << p;
      if (ctx->native()) EXPECT_EQ((*b)[p].log_assign, (*a)[p].log_assign) << "pair " << p;
      EXPECT_EQ((*b)[p].m0, (*a)[p].m0) << "pair " << p;
    }
  }, /*other_schedules=*/false);
}

}  // namespace pomona::test
