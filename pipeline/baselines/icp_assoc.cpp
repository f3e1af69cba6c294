#include "pipeline/baselines/icp_assoc.h"

#include "pipeline/assoc/hungarian.h"
#include "pipeline/baselines/icp_align_pcl.h"

namespace pomona {

FruitletCentroids CentroidsOf(const ClusterCloud& c, const Eigen::Matrix4f& T) {
  FruitletCentroids out;
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>();
  for (const auto& f : c.fruitlets) {
    out.all.push_back(f.id);
    if (f.points.empty()) continue;
    out.ids.push_back(f.id);
    out.centroids.push_back(R * f.Centroid() + t);
  }
  return out;
}

Association AssignByCost(const std::vector<int>& ids_a, const std::vector<int>& ids_b,
                         const std::vector<std::vector<double>>& cost, double max_cost) {
  Association r;
  if (!ids_a.empty() && !ids_b.empty()) {
    const auto assign = HungarianAssign(cost);
    for (size_t i = 0; i < assign.size(); ++i) {
      const int j = assign[i];
      if (j >= 0 && cost[i][j] < max_cost) r.matches.push_back({ids_a[i], ids_b[j], static_cast<float>(-cost[i][j])});
    }
  }
  return r;
}

IcpAssocResult IcpAssoc(const ClusterCloud& a, const ClusterCloud& b, const IcpAssocParams& p) {
  auto packed = [](const ClusterCloud& c) {
    std::vector<float> xyz;
    for (const auto& f : c.fruitlets)
      for (const auto& q : f.points) xyz.insert(xyz.end(), {q.x(), q.y(), q.z()});
    return xyz;
  };
  const IcpAlignResult align =
      IcpAlignPcl(packed(a), packed(b), p.voxel_m, p.coarse_distance_m, p.fine_distance_m, p.max_iterations);
  IcpAssocResult out;
  out.transform = Eigen::Map<const Eigen::Matrix4f>(align.transform.data());
  out.converged = align.converged;
  const FruitletCentroids A = CentroidsOf(a, out.transform), B = CentroidsOf(b);
  const auto &ca = A.centroids, &cb = B.centroids;
  std::vector<std::vector<double>> cost(ca.size(), std::vector<double>(cb.size()));
  for (size_t i = 0; i < ca.size(); ++i)
    for (size_t j = 0; j < cb.size(); ++j) cost[i][j] = (ca[i] - cb[j]).norm();
  out.association = AssignByCost(A.ids, B.ids, cost, p.reject_m);
  CompleteUnmatched(out.association, A.all, B.all);
  return out;
}

}  // namespace pomona
