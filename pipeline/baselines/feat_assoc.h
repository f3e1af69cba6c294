// Feat-Assoc, the paper's third baseline in the form this project can run. The paper's
// Loftr-Assoc matches the two captures' left images with LoFTR's dense learned features and
// counts the matches that fall inside each pair of masks; LoFTR's network is not available here,
// so the dense features are SIFT descriptors (OpenCV) on a grid inside every mask
// (dense_step_px apart, dense_size_px patches), matched as mutual nearest neighbours. A RANSAC
// fundamental matrix over those matches and the matches of SIFT keypoints detected around the
// masks (Lowe's ratio test) checks them against the two poses' epipolar geometry. Each inlier
// whose ends lie in mask i of A and mask j of B is a vote for (i, j); the Hungarian method
// assigns fruitlets on the votes, keeping pairs with at least `min_votes`. What differs from
// Loftr-Assoc: hand-made descriptors (no learned coarse-to-fine matching, no attention over
// the whole image), computed inside the masks only.
#pragma once
#include <string>

#include "pipeline/assoc/associator.h"

namespace pomona {

struct FeatAssocParams {
  // Chosen on a validation orchard's train and val splits (seed 4242, 10 clusters; grid over
  // dense_size_px 32, ransac_px 8 / 20, min_votes 1 / 2 / 4: docs/results.md), never on test
  // splits or evaluation orchards.
  float ratio = 0.8f;        // Lowe's ratio test on the detected features' matches
  float ransac_px = 20.0f;   // epipolar distance for a RANSAC inlier (pixels)
  int min_votes = 1;         // votes a fruitlet pair needs to be matched
  int max_features = 4000;   // SIFT features per image
  int margin_px = 48;        // detected features: the masks dilated by this much
  float contrast = 0.01f;    // SIFT's contrast threshold (detected features)
  int dense_step_px = 4;     // a dense descriptor every this many pixels inside each mask
  int dense_size_px = 32;    // the dense descriptors' patch size (pixels)
};

// The capture folder a cloud was extracted from: its source when that is a capture folder, or
// DATASET/<name> for DATASET/clouds/<name>.ply (as `pomona extract-dataset` writes them); "" if none.
std::string CaptureFolderOf(const ClusterCloud& cloud);

}  // namespace pomona
