// The plant model (pomona_plants.safetensors, laser scans): its optimal assignment and its views,
// on its golden pairs, every backend.
#include <cmath>
#include <filesystem>

#include "pipeline/assoc/hungarian.h"
#include "pomona/matcher.h"
#include "runtime/weights.h"
#include "tests/harness.h"
#include "tests/matcher/golden.h"

namespace pomona::test {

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
  const auto found = FindModelFile("pomona_plants.safetensors"), found_golden = FindModelFile("pomona_plants.golden.safetensors");
  ASSERT_TRUE(found.ok() && found_golden.ok()) << (found.ok() ? found_golden.error() : found.error());
  const std::string model = *found, golden = *found_golden;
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
  }, /*other_schedules=*/false);  // the matcher under the other schedules: MatcherMatchesShippedGolden
}

// Views: Run's log assignment is the mean of the one-view model's log assignments of the pairs
// with both images turned about z by each angle (model.py turned_about_z), and its matches the
// assignment rule on that mean. The plant model on its golden pairs, every backend.
TEST_F(DeviceTest, MatcherViewsAverageTheTurnedPairs) {
  const auto found = FindModelFile("pomona_plants.safetensors"), found_golden = FindModelFile("pomona_plants.golden.safetensors");
  ASSERT_TRUE(found.ok() && found_golden.ok()) << (found.ok() ? found_golden.error() : found.error());
  const std::string model = *found, golden = *found_golden;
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
  }, /*other_schedules=*/false);  // the matcher under the other schedules: MatcherMatchesShippedGolden
}

}  // namespace pomona::test
