// Vulkan vs PyTorch parity of the whole matcher (shape encoder + transformer + assignment).
// Uses models/*.golden.safetensors beside its model when one ships, and always a randomly
// initialised model + golden written by tests/pipeline/matcher_golden.py with the project's
// tools/train code (so the test covers the real PyTorch model before any training).
#include "pipeline/matcher/matcher.h"
#include "pipeline/matcher/model_path.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <unistd.h>

#include "pipeline/assoc/hungarian.h"
#include "pipeline/matcher/host_assignment.h"
#include "runtime/weights.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

namespace pomona::test {

namespace {

struct Golden {
  std::vector<ClusterPair> pairs;
  std::vector<Cloud> clouds;
  std::vector<float> desc, log_assign, m0, m1;
  uint32_t G = 0, T = 0;
};

Golden ReadGolden(const std::string& path) {
  auto w = Weights::Open(path).value();
  Golden g;
  auto pts = w->Get("points").value();
  auto pshape = w->Info("points").value()->shape;
  auto pc = w->Get("point_counts").value();
  auto idx = w->Get("token_index").value();
  auto cnt = w->Get("counts").value();
  g.G = uint32_t(cnt.size() / 2);
  g.T = uint32_t(w->Info("matches0").value()->shape[1]);
  g.pairs.resize(g.G);
  // points: packed [sum of point_counts, 3] (tools/train/export.py now) or zero-padded [F, Pmax, 3].
  const size_t F = pc.size();
  const bool padded = pshape.size() == 3;
  size_t row = 0;
  for (size_t f = 0; f < F; ++f) {
    Cloud c(static_cast<size_t>(pc[f]));
    if (padded) row = f * size_t(pshape[1]);
    for (size_t i = 0; i < c.size(); ++i, ++row)
      for (int a = 0; a < 3; ++a) c[i][a] = pts[row * 3 + a];
    const int gi = int(idx[f * 3]), side = int(idx[f * 3 + 1]), t = int(idx[f * 3 + 2]);
    auto& v = side ? g.pairs[gi].b : g.pairs[gi].a;
    if (v.size() <= size_t(t)) v.resize(t + 1);
    v[t] = c;
    g.clouds.push_back(c);
  }
  g.desc = w->Get("shape_descriptors").value();
  g.log_assign = w->Get("log_assignment").value();
  g.m0 = w->Get("matches0").value();
  g.m1 = w->Get("matches1").value();
  return g;
}

// `tol`: 1e-4 for fp32; the bf16 tiles are held to the 1e-3 the speed issue sets, matches identical.
// The golden pairs also run `copies` times in one batch (at least twice), so that a batch of
// many pairs (many rows per encoder and transformer dispatch) is checked too.
void CheckParity(const std::shared_ptr<Context>& ctx, const std::string& model, const std::string& golden,
                 double tol = 1e-4, int copies = 2) {
  auto m = Matcher::Load(ctx, model);
  ASSERT_TRUE(m.ok()) << m.error();
  Golden g = ReadGolden(golden);
  auto desc = (*m)->ShapeDescriptors(g.clouds);
  ASSERT_TRUE(desc.ok()) << desc.error();
  const double de = RelError(*desc, g.desc);
  ::testing::Test::RecordProperty("shape_descriptor_rel_error", std::to_string(de));
  EXPECT_TRUE(ErrorWithin(de, tol)) << "shape descriptors";
  MatcherRunOptions o;
  o.log_assign = true;
  auto r = (*m)->Run(g.pairs, o);
  ASSERT_TRUE(r.ok()) << r.error();
  std::vector<float> la;
  for (const auto& p : *r) la.insert(la.end(), p.log_assign.begin(), p.log_assign.end());
  const double le = RelError(la, g.log_assign);
  ::testing::Test::RecordProperty("log_assignment_rel_error", std::to_string(le));
  std::printf("parity %s: shape descriptors rel err %.3g, log assignment rel err %.3g\n", model.c_str(), de, le);
  EXPECT_TRUE(ErrorWithin(le, tol)) << "log assignment";
  int matches = 0;
  for (uint32_t p = 0; p < g.G; ++p) {
    for (size_t i = 0; i < (*r)[p].m0.size(); ++i) {
      EXPECT_EQ((*r)[p].m0[i], int(g.m0[p * g.T + i])) << "pair " << p << " A " << i;
      matches += (*r)[p].m0[i] >= 0;
    }
    for (size_t j = 0; j < (*r)[p].m1.size(); ++j) EXPECT_EQ((*r)[p].m1[j], int(g.m1[p * g.T + j])) << "pair " << p;
  }
  ::testing::Test::RecordProperty("matches", matches);

  // Every cloud `copies` times in one batch (as a capture recurs in all its pairs), every other
  // copy reversed: each distinct cloud is encoded once and copied to its rows, and no copy's
  // result may change.
  std::vector<ClusterPair> many;
  for (int c = 0; c < std::max(2, copies); ++c)
    if (c % 2) many.insert(many.end(), g.pairs.rbegin(), g.pairs.rend());
    else many.insert(many.end(), g.pairs.begin(), g.pairs.end());
  auto r2 = (*m)->Run(many, o);
  ASSERT_TRUE(r2.ok()) << r2.error();
  for (int c = 0; c < std::max(2, copies); ++c) {
    std::vector<float> copy;
    for (uint32_t p = 0; p < g.G; ++p) {
      const auto& q = (*r2)[c * g.G + (c % 2 ? g.G - 1 - p : p)];
      copy.insert(copy.end(), q.log_assign.begin(), q.log_assign.end());
      EXPECT_EQ(q.m0, (*r)[p].m0) << "copy " << c << " pair " << p;
    }
    EXPECT_TRUE(WithinRel(copy, g.log_assign, tol)) << "repeated clouds, copy " << c;
  }
}

std::string RandomModelDir() {
  static std::string dir = [] {
    const std::string d = TempDir("pomona_matcher", "");  // removed when the test process exits
    const std::string cmd = "/usr/bin/python3 " + std::string(POMONA_SOURCE_DIR) +
                            "/tests/pipeline/matcher_golden.py " + d + " 6 " + std::to_string(FreshSeed() % 100000) +
                            " > " + d + "/log.txt 2>&1";
    if (std::system(cmd.c_str()) != 0) return std::string();
    return d;
  }();
  return dir;
}

bool HaveTorchModel() {
  return std::filesystem::exists(std::string(POMONA_SOURCE_DIR) + "/tools/train/model.py") &&
         std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") == 0;
}

}  // namespace

TEST_F(DeviceTest, MatcherMatchesPyTorchRandomModel) {
  ForEachBackend([&] {
    if (!HaveTorchModel()) GTEST_SKIP() << "no /usr/bin/python3 torch or tools/train/model.py";
    const std::string d = RandomModelDir();
    ASSERT_FALSE(d.empty()) << "matcher_golden.py failed";
    CheckParity(ctx, d + "/random.safetensors", d + "/random.golden.safetensors");
  });
}

// `check(model, golden)` for every shipped model with a golden file.
void CheckShippedGoldens(const std::function<void(const std::string&, const std::string&)>& check) {
  const std::string models = std::string(POMONA_SOURCE_DIR) + "/models";
  int n = 0;
  if (std::filesystem::exists(models))
    for (const auto& e : std::filesystem::directory_iterator(models)) {
      const std::string p = e.path().string();
      const std::string suffix = ".golden.safetensors";
      if (p.size() > suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0) {
        const std::string model = p.substr(0, p.size() - suffix.size()) + ".safetensors";
        if (!std::filesystem::exists(model)) continue;
        check(model, p);
        ++n;
      }
    }
  if (!n) GTEST_SKIP() << "no models/*.golden.safetensors yet";
}

TEST_F(DeviceTest, MatcherMatchesShippedGolden) {
  ForEachBackend([&] {
    CheckShippedGoldens([&](const std::string& model, const std::string& golden) { CheckParity(ctx, model, golden); });
  });
}

// The native backend's bf16 sparse convolutions (AMX CPUs) keep every shipped model's golden
// pairs within 1e-3 and their matches identical.
TEST_F(DeviceTest, MatcherMatchesShippedGoldenInBf16) {
  const auto bf16 = NativeBf16Context();
  if (!bf16) GTEST_SKIP() << "this CPU has no AMX-BF16 tiles";
  CheckShippedGoldens(
      [&](const std::string& model, const std::string& golden) { CheckParity(bf16, model, golden, 1e-3, 32); });
}

// Every model file in models/ (the shared shape encoder file aside) loads and checks out
// against its config, ablations included (they have no golden file).
TEST_F(DeviceTest, MatcherLoadsEveryShippedModel) {
  const std::string models = std::string(POMONA_SOURCE_DIR) + "/models";
  if (!std::filesystem::exists(models)) GTEST_SKIP() << "no models/";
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
  const std::string src = std::string(POMONA_SOURCE_DIR) + "/models/pomona_assoc.safetensors";
  if (!std::filesystem::exists(src)) GTEST_SKIP() << "no shipped model";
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

TEST_F(DeviceTest, MatcherRejectsMisfitTensorByName) {
  if (!HaveTorchModel()) GTEST_SKIP() << "no /usr/bin/python3 torch or tools/train/model.py";
  const std::string d = RandomModelDir();
  ASSERT_FALSE(d.empty());
  auto m = Matcher::Load(ctx, d + "/bad.safetensors");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("layers.1.cross_block.attn.k.weight"), std::string::npos) << m.error();
}

// Scans default to the plant model, stereo captures to the fruitlet one; an ablation names its own.
TEST(ModelPath, ScansDefaultToThePlantModel) {
  const char* env = std::getenv("POMONA_MODEL");
  const std::string saved = env ? env : "";
  ::unsetenv("POMONA_MODEL");
  const auto name = [](bool scans, const std::string& ablation) {
    auto r = ResolveModelPath("", ablation, scans);
    return r.ok() ? std::filesystem::path(*r).filename().string() : r.error();
  };
  EXPECT_EQ(name(true, ""), "pomona_plants.safetensors");
  EXPECT_EQ(name(false, ""), "pomona_assoc.safetensors");
  EXPECT_EQ(name(true, "no-pos"), "pomona_assoc_no-pos.safetensors");
  EXPECT_EQ(*ResolveModelPath("given.safetensors", "", true), "given.safetensors");
  if (!saved.empty()) ::setenv("POMONA_MODEL", saved.c_str(), 1);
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

// m0 / m1 of one pair are the Hungarian assignment of its own log assignment (valid block),
// each kept where exp(P) > threshold.
static void ExpectOptimalMatches(const PairMatches& q, uint32_t T, float threshold, size_t pair) {
  const size_t na = q.m0.size(), nb = q.m1.size(), T1 = T + 1;
  std::vector<std::vector<double>> cost(na, std::vector<double>(nb));
  for (size_t i = 0; i < na; ++i)
    for (size_t j = 0; j < nb; ++j) cost[i][j] = -q.log_assign[i * T1 + j];
  const auto col = HungarianAssign(cost);
  for (size_t i = 0; i < na; ++i) {
    const bool keep = col[i] >= 0 && std::exp(-cost[i][size_t(col[i])]) > threshold;
    EXPECT_EQ(q.m0[i], keep ? col[i] : -1) << "pair " << pair << " A " << i;
    if (keep) EXPECT_EQ(q.m1[size_t(col[i])], int(i));
  }
}

TEST_F(DeviceTest, MatcherOptimalAssignmentIsHungarianOnItsLogAssignment) {
  const std::string model = std::string(POMONA_SOURCE_DIR) + "/models/pomona_plants.safetensors";
  const std::string golden = std::string(POMONA_SOURCE_DIR) + "/models/pomona_plants.golden.safetensors";
  if (!std::filesystem::exists(model) || !std::filesystem::exists(golden)) GTEST_SKIP() << "no shipped plant model";
  ForEachBackend([&] {
    auto m = Matcher::Load(ctx, model);
    ASSERT_TRUE(m.ok()) << m.error();
    ASSERT_TRUE((*m)->config().optimal_assignment) << "the plant model's card names the optimal assignment";
    Golden g = ReadGolden(golden);
    MatcherRunOptions o;
    o.log_assign = true;
    auto r = (*m)->Run(g.pairs, o);
    ASSERT_TRUE(r.ok()) << r.error();
    for (size_t p = 0; p < g.pairs.size(); ++p) ExpectOptimalMatches((*r)[p], g.T, (*m)->config().threshold, p);
  });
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

// Views: Run's log assignment is the mean of the one-view model's log assignments of the pairs
// with both images turned about z by each angle (model.py turned_about_z), and its matches the
// assignment rule on that mean. The plant model on its golden pairs, every backend.
TEST_F(DeviceTest, MatcherViewsAverageTheTurnedPairs) {
  const std::string model = std::string(POMONA_SOURCE_DIR) + "/models/pomona_plants.safetensors";
  const std::string golden = std::string(POMONA_SOURCE_DIR) + "/models/pomona_plants.golden.safetensors";
  if (!std::filesystem::exists(model) || !std::filesystem::exists(golden)) GTEST_SKIP() << "no shipped plant model";
  auto card = Weights::Open(model).value()->metadata().at("model_card");
  MatcherConfig views = ConfigFromModelCard(card).value(), one = views;
  views.view_rotations_deg = {-10.0, 0.0, 10.0};
  one.view_rotations_deg.clear();
  const Golden g = ReadGolden(golden);
  auto turned = [&](double deg) {
    const double a = deg * (M_PI / 180.0), c = std::cos(a), s = std::sin(a);
    std::vector<ClusterPair> out = g.pairs;
    for (auto& q : out)
      for (auto* side : {&q.a, &q.b})
        for (auto& cl : *side)
          for (auto& p : cl) {
            const double x = p[0], y = p[1];
            p[0] = float(c * x - s * y);
            p[1] = float(s * x + c * y);
          }
    return out;
  };
  ForEachBackend([&] {
    auto mv = Matcher::Load(ctx, model, &views);
    auto m1 = Matcher::Load(ctx, model, &one);
    ASSERT_TRUE(mv.ok() && m1.ok()) << (mv.ok() ? m1.error() : mv.error());
    MatcherRunOptions o;
    o.log_assign = true;
    auto r = (*mv)->Run(g.pairs, o);
    ASSERT_TRUE(r.ok()) << r.error();
    std::vector<std::vector<float>> mean(g.pairs.size());
    for (double deg : views.view_rotations_deg) {
      auto rv = (*m1)->Run(turned(deg), o);
      ASSERT_TRUE(rv.ok()) << rv.error();
      for (size_t p = 0; p < g.pairs.size(); ++p) {
        auto& acc = mean[p];
        if (acc.empty()) acc.assign((*rv)[p].log_assign.size(), 0.f);
        for (size_t k = 0; k < acc.size(); ++k) acc[k] += (*rv)[p].log_assign[k];
      }
    }
    EXPECT_EQ((*mv)->stats().pairs, g.pairs.size());
    for (size_t p = 0; p < g.pairs.size(); ++p) {
      const auto& q = (*r)[p];
      ASSERT_EQ(q.log_assign.size(), mean[p].size());
      for (size_t k = 0; k < mean[p].size(); ++k)
        ASSERT_NEAR(q.log_assign[k], mean[p][k] / 3.f, 1e-5f * (1.f + std::fabs(mean[p][k] / 3.f))) << "pair " << p;
      ExpectOptimalMatches(q, g.T, views.threshold, p);
    }
  });
}

// The host's mutual argmax (what a model with views runs on its mean) gives the device's
// matches and scores from the same log assignment: the fruitlet model on its golden pairs.
TEST_F(DeviceTest, HostMutualMatchesAreTheDevices) {
  const std::string model = std::string(POMONA_SOURCE_DIR) + "/models/pomona_assoc.safetensors";
  const std::string golden = std::string(POMONA_SOURCE_DIR) + "/models/pomona_assoc.golden.safetensors";
  if (!std::filesystem::exists(model) || !std::filesystem::exists(golden)) GTEST_SKIP() << "no shipped fruitlet model";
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
  });
}

}  // namespace pomona::test
