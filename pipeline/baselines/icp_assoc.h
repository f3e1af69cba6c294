// ICP-Assoc, the paper's first baseline: align A's whole cluster cloud onto B's with ICP
// (coarse then fine correspondence distance), then assign fruitlets by the Hungarian method
// on the distances between transformed centroids, discarding matches farther than a cut-off.
#pragma once
#include <Eigen/Core>

#include "pipeline/assoc/association.h"
#include "pomona/cluster.h"

namespace pomona {

struct IcpAssocParams {
  float voxel_m = 0.001f;          // downsample both clusters before ICP
  float coarse_distance_m = 0.03f; // first ICP pass: max correspondence distance
  float fine_distance_m = 0.003f;  // second pass
  int max_iterations = 50;         // per pass
  float reject_m = 0.010f;         // matches at or beyond this distance are dropped
};

struct IcpAssocResult {
  Association association;
  Eigen::Matrix4f transform = Eigen::Matrix4f::Identity();  // A -> B
  bool converged = false;
};

IcpAssocResult IcpAssoc(const ClusterCloud& a, const ClusterCloud& b, const IcpAssocParams& params = {});

// Shared with Desc-Assoc: a cluster's fruitlet ids (all, and those with a cloud) and the
// centroids of those with one, moved by T.
struct FruitletCentroids {
  std::vector<int> all, ids;
  std::vector<Eigen::Vector3f> centroids;
};
FruitletCentroids CentroidsOf(const ClusterCloud& c, const Eigen::Matrix4f& T = Eigen::Matrix4f::Identity());

// Shared with Desc-Assoc: Hungarian assignment on a cost matrix between the fruitlets with a
// cloud, keeping assignments with cost < max_cost; score = -cost.
Association AssignByCost(const std::vector<int>& ids_a, const std::vector<int>& ids_b,
                         const std::vector<std::vector<double>>& cost, double max_cost);

}  // namespace pomona
