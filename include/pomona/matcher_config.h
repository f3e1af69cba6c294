// The matcher's vocabulary, shared by its modules and the composer (matcher.h): the model's
// configuration (from the model card the exporter writes, tools/train/export.py), a fruitlet
// cloud, a pair of clusters and a pair's matches.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/status.h"

namespace pomona {

struct MatcherConfig {
  uint32_t d_model = 256, n_heads = 8, n_layers = 4, ffn_mult = 2, max_tokens = 12, shape_dim = 256;
  std::vector<uint32_t> encoder_channels = {16, 32, 64, 128, 256};
  double voxel_size = 0.03;
  float pos_scale = 20.f, layernorm_eps = 1e-5f, threshold = 0.1f;
  bool use_shape = true, use_pos = true;
  // Positional descriptor input: the 4 PCA-box corners at the median third coordinate
  // (stereo clouds, the default) or the full box's 8 corners (laser scans, pos_mode "box").
  bool pos_box = false;
  // pos_norm "image_rms": each image's corners divided by the RMS distance of its points from
  // the image's origin (plants of any size give corners of one magnitude; model.py image_scale).
  bool pos_norm_rms = false;
  // assignment "optimal": matches are the one-to-one assignment of largest total log
  // assignment over the valid block (Hungarian, on the host) instead of the mutual argmax;
  // either keeps a pair whose exp(P) exceeds the threshold (model.py assign_matches).
  bool optimal_assignment = false;
  // view_rotations_deg: each pair matched as seen from these headings (both images turned
  // about the vertical), the log assignments averaged before the assignment rule; empty: once.
  std::vector<double> view_rotations_deg;
  uint32_t corner_values() const { return pos_box ? 24 : 12; }
};

using Cloud = std::vector<std::array<float, 3>>;  // metres, in the image's centred frame

struct ClusterPair {
  std::vector<Cloud> a, b;  // at most max_tokens fruitlets each
};

// A pair whose clouds stay the caller's: in a batch each capture's clouds are in many pairs,
// and by reference they are neither copied nor hashed into the descriptor cache once a pair.
struct ClusterPairRef {
  std::vector<const Cloud*> a, b;  // at most max_tokens fruitlets each; alive for the Run
};

struct PairMatches {
  std::vector<int32_t> m0, m1;  // partner index or -1, per fruitlet of A / of B
  std::vector<float> scores0;   // exp(P) of A's matches (0 when unmatched)
  std::vector<float> log_assign;  // (T+1)^2, when requested
};

// The config in a model card's JSON (`config` object), over the defaults.
Result<MatcherConfig> ConfigFromModelCard(const std::string& json);

}  // namespace pomona
