// Matcher: the association model (paper Sec. III-B..III-E) on the device, for a batch of many
// cluster pairs in one stream with one readback at the end. Its modules, named as in
// tools/train/model.py (FruitletMatcher):
//   ShapeEncoder       shape_encoder.h: voxelize (GPU hash) -> stem conv K=3 -> one block
//                      [conv K=2 s2, conv K=3] per further encoder level -> mean pool per
//                      fruitlet (once per distinct cloud, cached), placed in the token layout:
//                      chunks of pairs with the same N (their larger side's fruitlet count),
//                      [pairs, 2, N, 256] each, so the layers below run on the clusters' rows
//   tokens             shape_proj(d) + PositionalEncoder (positional_encoder.h) of the corners
//   TransformerLayer   transformer_layer.h: self block then cross block, each pre-norm
//                      (layernorm, q|k|v gemm, attention, out gemm, residual add; layernorm,
//                      ffn gemm gelu, gemm, residual add), n_layers of them
//   MatchAssignment    match_assignment.h: [final_proj; matchability] gemm -> dual_softmax (log
//                      assignment + mutual argmax + threshold), the last layer's head only.
// Weights come only from the exported safetensors file (tools/train/export.py, names of
// FruitletMatcher.state_dict(); F32 or F16, widened to fp32) and, when its metadata names
// one, the shared shape encoder file beside it (runtime/weights.h); every tensor is checked
// against the config and a mismatch is rejected naming the tensor. Geometry on the host is float64 as in tools/train/model.py
// (PCA frame, shape normalisation, box corners); the voxelisation itself runs on the device.
#pragma once
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "pomona/context.h"
#include "pomona/matcher_config.h"

namespace pomona {

class Weights;  // runtime/weights.h inside the project

struct MatcherRunOptions {
  bool log_assign = false;   // also read back the log-assignment matrices
  bool timestamps = false;   // per-kernel device times in timings()
  // Encoder chunk (fruitlets whose points fit); 0 by device: 2^12 on the native backend, whose
  // pool threads each take whole chunks (a chunk's activations and kernel maps stay in that
  // core's caches), 2^18 on a Vulkan device, which wants the work in few wide dispatches.
  uint64_t chunk_points = 0;
  // Transformer chunk (pairs of one token count); 0 by device: 32 on the native backend, whose
  // pool threads then each take whole chunks of a wave of up to 512 pairs (Stream lanes), 512
  // on a Vulkan device (a wave's chunks interleaved, one barrier a step).
  uint32_t chunk_pairs = 0;
};

// Where Run's time went, summed over the calls so far (wall clock): the host's gathering of
// inputs (box corners, shape normalisation) and recording, then the one stream's run, split
// between the shape encoder (only for fruitlets not encoded before: a capture's fruitlets are
// encoded once, whatever the pairs and calls they recur in) and the transformer as the
// stream's phases measured them (Stream::Phase; all of it transformer on a device without
// timestamps).
struct MatcherStats {
  double host_ms = 0, encoder_ms = 0, transformer_ms = 0;
  // fruitlets_reused: the pairs' fruitlet tokens whose descriptor was not encoded for them (the
  // cache's, or their image's within the call).
  uint64_t fruitlets_encoded = 0, fruitlets_reused = 0, pairs = 0;
  // The device work of Run's streams (and ShapeDescriptors'): their submissions,
  // dispatches (host tasks on the native backend), barriers (runtime/stream.h's rule), commands
  // (dispatches, copies and fills: a stream that ordered every command after the one before
  // would put commands - streams barriers) and bytes through the staging area.
  uint64_t streams = 0, dispatches = 0, barriers = 0, commands = 0, staged_bytes = 0;
  // The context's queue submissions and host waits (every transfer's included) since it was made.
  uint64_t context_submits = 0, context_waits = 0;
};

class Matcher {
 public:
  // Reads the config from the file's model card when present (else `cfg`), checks every tensor.
  static Result<std::unique_ptr<Matcher>> Load(std::shared_ptr<Context> ctx, const std::string& path,
                                               const MatcherConfig* cfg = nullptr);
  static Result<std::unique_ptr<Matcher>> FromWeights(std::shared_ptr<Context> ctx, const Weights& w,
                                                      const MatcherConfig& cfg);
  ~Matcher();

  const MatcherConfig& config() const { return cfg_; }
  Result<std::vector<PairMatches>> Run(const std::vector<ClusterPair>& pairs, const MatcherRunOptions& o = {});
  // The same for pairs by reference (matcher_config.h): the same results.
  Result<std::vector<PairMatches>> Run(const std::vector<ClusterPairRef>& pairs, const MatcherRunOptions& o = {});
  // Shape descriptors [n, shape_dim] of clouds (the encoder alone, one stream).
  Result<std::vector<float>> ShapeDescriptors(const std::vector<Cloud>& clouds, const MatcherRunOptions& o = {});
  std::vector<KernelTiming> timings() const { return timings_; }
  MatcherStats stats() const;
  // Forgets every fruitlet's cached descriptor and corners (benchmarks of one repeated batch).
  void ClearCache();
  // How many fruitlets' shape descriptors the device keeps between runs (65536 by default; at
  // most what one storage binding holds, at least one pair's 2 * max_tokens): a bound on the
  // cache's device memory, shape_dim floats a fruitlet. A run with more fruitlets than that goes
  // in slices of pairs. Clears the cache.
  void SetCacheCapacity(size_t fruitlets);
  size_t cache_capacity() const;

 private:
  struct FruitletMatcher;  // the modules and their activations (matcher.cpp)
  Matcher() = default;
  Result<std::vector<PairMatches>> RunView(const std::vector<ClusterPairRef>& pairs, const MatcherRunOptions& o);
  bool OneView() const;  // config.view_rotations_deg asks for no turned view
  MatcherConfig cfg_;
  std::unique_ptr<FruitletMatcher> model_;
  std::vector<KernelTiming> timings_;
};

}  // namespace pomona
