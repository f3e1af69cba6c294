// The matcher's golden files (models/*.golden.safetensors, written by tools/train/export.py and
// tests/pipeline/matcher_golden.py): reading them and checking a Matcher against them.
#pragma once
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pomona/matcher.h"
#include "pipeline/matcher/model_path.h"
#include "runtime/weights.h"
#include "tests/harness.h"

namespace pomona::test {

struct Golden {
  std::vector<ClusterPair> pairs;
  std::vector<Cloud> clouds;
  std::vector<float> desc, log_assign, m0, m1;
  std::vector<uint32_t> pair_of;  // each cloud's pair
  uint32_t G = 0, T = 0;
};

inline Golden ReadGolden(const std::string& path) {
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
    g.pair_of.push_back(uint32_t(gi));
  }
  g.desc = w->Get("shape_descriptors").value();
  g.log_assign = w->Get("log_assignment").value();
  g.m0 = w->Get("matches0").value();
  g.m1 = w->Get("matches1").value();
  return g;
}

// The first `pairs` golden pairs alone, with their clouds, descriptors, log assignments and matches.
inline Golden FirstPairs(const Golden& g, uint32_t pairs) {
  if (pairs >= g.G) return g;
  Golden s;
  s.G = pairs;
  s.T = g.T;
  s.pairs.assign(g.pairs.begin(), g.pairs.begin() + pairs);
  const size_t dim = g.clouds.empty() ? 0 : g.desc.size() / g.clouds.size();
  for (size_t f = 0; f < g.clouds.size(); ++f)
    if (g.pair_of[f] < pairs) {
      s.clouds.push_back(g.clouds[f]);
      s.pair_of.push_back(g.pair_of[f]);
      s.desc.insert(s.desc.end(), g.desc.begin() + f * dim, g.desc.begin() + (f + 1) * dim);
    }
  const size_t T1 = g.T + 1;
  s.log_assign.assign(g.log_assign.begin(), g.log_assign.begin() + pairs * T1 * T1);
  s.m0.assign(g.m0.begin(), g.m0.begin() + pairs * g.T);
  s.m1.assign(g.m1.begin(), g.m1.begin() + pairs * g.T);
  return s;
}

// A mutual-argmax decision that a change of the log assignment within the parity tolerance could
// flip: the best two entries of row `k` (is_row) or column `k` over the valid block lie within
// kTieMargin of each other, or exp of the best lies within kTieMargin (relative) of the
// threshold. With the log assignment held to 1e-4 relative (a few 1e-4 absolute on entries of
// magnitude 1-10), 1e-3 leaves a factor of a few.
constexpr double kTieMargin = 1e-3;
inline bool NearTie(const float* la, size_t T1, size_t na, size_t nb, size_t k, bool is_row, float threshold) {
  const size_t n = is_row ? nb : na;
  double best = -INFINITY, second = -INFINITY;
  for (size_t x = 0; x < n; ++x) {
    const double v = is_row ? la[k * T1 + x] : la[x * T1 + k];
    if (v > best) {
      second = best;
      best = v;
    } else if (v > second) {
      second = v;
    }
  }
  if (n == 0) return false;
  return best - second < kTieMargin || std::fabs(std::exp(best) - threshold) < kTieMargin * threshold;
}

// The shipped fruitlet model's path and its golden pairs, or what is missing.
inline Result<std::pair<std::string, Golden>> ShippedFruitletModel() {
  auto model = FindModelFile("pomona_assoc.safetensors");
  if (!model.ok()) return Fail("the shipped fruitlet model (" + model.error() + ")");
  const std::string golden = std::filesystem::path(*model).replace_extension(".golden.safetensors").string();
  if (!std::filesystem::exists(golden)) return Fail("the fruitlet model's golden file");
  return std::make_pair(*model, ReadGolden(golden));
}

// `tol`: 1e-4 for fp32; the bf16 tiles are held to the 1e-3 the speed issue sets, matches identical.
// The golden pairs also run `copies` times in one batch (at least twice), so that a batch of
// many pairs (many rows per encoder and transformer dispatch) is checked too. `max_pairs` (0: all)
// checks the first pairs only.
inline void CheckParity(const std::shared_ptr<Context>& ctx, const std::string& model, const std::string& golden,
                 double tol = 1e-4, int copies = 2, uint32_t max_pairs = 0) {
  auto m = Matcher::Load(ctx, model);
  ASSERT_TRUE(m.ok()) << m.error();
  Golden g = ReadGolden(golden);
  if (max_pairs) g = FirstPairs(g, max_pairs);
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
  // The matches are PyTorch's, but where PyTorch's own log assignment holds a near-tie that a
  // difference within the tolerance could flip (kTieMargin below); those are counted, and
  // must stay few.
  int matches = 0, ties = 0, rows = 0;
  const float threshold = (*m)->config().threshold;
  const size_t T1 = g.T + 1;
  for (uint32_t p = 0; p < g.G; ++p) {
    const float* gl = g.log_assign.data() + p * T1 * T1;
    const size_t na = (*r)[p].m0.size(), nb = (*r)[p].m1.size();
    std::vector<bool> tie_a(na), tie_b(nb);
    for (size_t i = 0; i < na; ++i) tie_a[i] = NearTie(gl, T1, na, nb, i, true, threshold);
    for (size_t j = 0; j < nb; ++j) tie_b[j] = NearTie(gl, T1, na, nb, j, false, threshold);
    for (size_t i = 0; i < na; ++i) {
      ++rows;
      const int want = int(g.m0[p * g.T + i]);
      if (tie_a[i] || (want >= 0 && tie_b[size_t(want)])) {
        ++ties;
        continue;
      }
      EXPECT_EQ((*r)[p].m0[i], want) << "pair " << p << " A " << i;
      matches += (*r)[p].m0[i] >= 0;
    }
    for (size_t j = 0; j < nb; ++j) {
      const int want = int(g.m1[p * g.T + j]);
      if (tie_b[j] || (want >= 0 && tie_a[size_t(want)])) continue;
      EXPECT_EQ((*r)[p].m1[j], want) << "pair " << p << " B " << j;
    }
  }
  ::testing::Test::RecordProperty("matches", matches);
  ::testing::Test::RecordProperty("near_ties", ties);
  // At most 5 % of the rows, and one more: a freshly drawn random model's 6-12 pairs (30-70
  // rows) may put one fruitlet more on a tie than the 5 % allows.
  EXPECT_LE(ties * 20, rows + 20) << ties << " of " << rows << " fruitlets are near-ties: the golden pairs check little";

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

// The folder the shipped models are found in at run time (model_path.h), or "" where none is.
inline std::string ShippedModelsDir() {
  auto p = FindModelFile("pomona_assoc.safetensors");
  return p.ok() ? std::filesystem::path(*p).parent_path().string() : std::string();
}

// `check(model, golden)` for every shipped model with a golden file.
inline void CheckShippedGoldens(const std::function<void(const std::string&, const std::string&)>& check) {
  const std::string models = ShippedModelsDir();
  int n = 0;
  if (!models.empty() && std::filesystem::exists(models))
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
  ASSERT_GT(n, 0) << "no *.golden.safetensors beside the shipped models in " << models;
}

}  // namespace pomona::test
