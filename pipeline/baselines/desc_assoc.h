// Desc-Assoc, the paper's second baseline (Riccardi et al.'s neighbour-histogram descriptor,
// with the paper's three changes): ICP on the local cluster volume aligns A onto B; each
// fruitlet is described by a histogram of the directions to every other fruitlet of its
// cluster (30 degree bins of azimuth and elevation, votes weighted by closeness); the
// radius term is dropped; fruitlets are assigned by the Hungarian method on
//   cost = w_position * |c_a - c_b| / 1 cm + w_histogram * L1(h_a, h_b) + w_spread * |s_a - s_b| / 1 cm
// (s = mean distance to the other fruitlets), keeping costs below max_cost.
#pragma once
#include <vector>

#include "pipeline/assoc/association.h"
#include "pomona/cluster.h"
#include "pipeline/baselines/icp_assoc.h"

namespace pomona {

struct DescAssocParams {
  // Tuned as the paper did (on training data only, never the test split): a grid over the four
  // on a separate 20-cluster orchard, its best five checked on the calibrated orchard's val
  // split (README "Calibration"). The older code's weights 0.75 / 2.0 / 2.5 with cut-off 3
  // scored F1 51.9 there, these 88.2.
  float w_position = 3.0f, w_histogram = 0.5f, w_spread = 0.5f;
  float max_cost = 6.0f;
  float bin_deg = 30.f;
  float volume_margin_m = 0.01f;  // local cluster volume: fruitlet bounding box + margin
  IcpAssocParams icp;
};

// Histogram of one fruitlet's neighbours (centroids of the other fruitlets), normalised to 1.
std::vector<float> NeighbourHistogram(const std::vector<Eigen::Vector3f>& centroids, size_t i, float bin_deg);

Association DescAssoc(const ClusterCloud& a, const ClusterCloud& b, const DescAssocParams& params = {});

}  // namespace pomona
