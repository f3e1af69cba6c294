#include "pipeline/baselines/desc_assoc.h"

#include <cmath>

namespace pomona {
namespace {

constexpr float kPi = 3.14159265358979f;

// The cluster's fruitlet points inside the bounding box of all fruitlet clouds plus a margin:
// the "local cluster volume" the paper registers instead of the whole scene.
ClusterCloud LocalVolume(const ClusterCloud& c, float margin) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
  for (const auto& f : c.fruitlets)
    for (const auto& p : f.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  ClusterCloud out = c;
  for (auto& f : out.fruitlets) {
    std::vector<Eigen::Vector3f> kept;
    for (const auto& p : f.points)
      if ((p.array() >= lo.array() - margin).all() && (p.array() <= hi.array() + margin).all()) kept.push_back(p);
    f.points = std::move(kept);
  }
  return out;
}

float Spread(const std::vector<Eigen::Vector3f>& c, size_t i) {
  if (c.size() < 2) return 0.f;
  float s = 0;
  for (size_t j = 0; j < c.size(); ++j)
    if (j != i) s += (c[j] - c[i]).norm();
  return s / static_cast<float>(c.size() - 1);
}

}  // namespace

std::vector<float> NeighbourHistogram(const std::vector<Eigen::Vector3f>& c, size_t i, float bin_deg) {
  const int az_bins = static_cast<int>(std::ceil(360.f / bin_deg)), el_bins = static_cast<int>(std::ceil(180.f / bin_deg));
  std::vector<float> h(static_cast<size_t>(az_bins * el_bins), 0.f);
  float total = 0;
  for (size_t j = 0; j < c.size(); ++j) {
    if (j == i) continue;
    const Eigen::Vector3f v = c[j] - c[i];
    const float d = v.norm();
    if (d <= 0) continue;
    const float az = std::atan2(v.y(), v.x()) + kPi;                 // 0..2pi
    const float el = std::acos(std::clamp(v.z() / d, -1.f, 1.f));     // 0..pi
    const int a = std::min(az_bins - 1, static_cast<int>(az / (bin_deg * kPi / 180.f)));
    const int e = std::min(el_bins - 1, static_cast<int>(el / (bin_deg * kPi / 180.f)));
    const float w = 1.f / (1.f + d / 0.01f);  // nearer neighbours weigh more
    h[static_cast<size_t>(e * az_bins + a)] += w;
    total += w;
  }
  if (total > 0)
    for (auto& x : h) x /= total;
  return h;
}

Association DescAssoc(const ClusterCloud& a, const ClusterCloud& b, const DescAssocParams& p) {
  const auto icp = IcpAssoc(LocalVolume(a, p.volume_margin_m), LocalVolume(b, p.volume_margin_m), p.icp);
  const FruitletCentroids A = CentroidsOf(a, icp.transform), B = CentroidsOf(b);
  const auto &ca = A.centroids, &cb = B.centroids;
  std::vector<std::vector<double>> cost(ca.size(), std::vector<double>(cb.size()));
  for (size_t i = 0; i < ca.size(); ++i) {
    const auto ha = NeighbourHistogram(ca, i, p.bin_deg);
    const float sa = Spread(ca, i);
    for (size_t j = 0; j < cb.size(); ++j) {
      const auto hb = NeighbourHistogram(cb, j, p.bin_deg);
      float l1 = 0;
      for (size_t k = 0; k < ha.size(); ++k) l1 += std::abs(ha[k] - hb[k]);
      cost[i][j] = p.w_position * (ca[i] - cb[j]).norm() / 0.01f + p.w_histogram * l1 +
                   p.w_spread * std::abs(sa - Spread(cb, j)) / 0.01f;
    }
  }
  Association r = AssignByCost(A.ids, B.ids, cost, p.max_cost);
  CompleteUnmatched(r, A.all, B.all);
  return r;
}

}  // namespace pomona
