// Feat-Assoc, the paper's third baseline in the form this project can run: the paper's
// Loftr-Assoc matches the two captures' left images with LoFTR's dense learned features and
// counts the matches that fall inside each pair of masks. LoFTR's network is not available here,
// so the features are SIFT's (OpenCV), detected in the masks' neighbourhood, matched by nearest
// neighbour with Lowe's ratio test, and kept when a RANSAC fundamental matrix (the two poses'
// epipolar geometry) agrees with them. Each kept match whose ends lie in mask i of A and mask j
// of B is a vote for (i, j); the Hungarian method assigns fruitlets on the votes and a pair is
// kept with at least `min_votes`. Sparse features on smooth fruitlet skin give far fewer votes
// than LoFTR's dense ones: the figure is Feat-Assoc's, not the paper's Loftr-Assoc's.
#pragma once
#include <string>

#include "pipeline/assoc/associator.h"

namespace pomona {

struct FeatAssocParams {
  // Chosen on the validation orchard's train and val splits (docs/results.md), never on test
  // or evaluation orchards.
  float ratio = 0.8f;        // Lowe's ratio test
  float ransac_px = 3.0f;    // epipolar distance for a RANSAC inlier (pixels)
  int min_votes = 3;         // votes a fruitlet pair needs to be matched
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
