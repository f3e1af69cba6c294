// ShapeEncoder (paper Sec. III-B, model.py): sparse voxel convolutions on the device.
//   voxelize (GPU hash) -> stem conv K=3 (1 -> C[0]) -> one block per further level,
//   [conv K=2 s2 (C[i] -> C[i+1]), conv K=3], ReLU after each -> mean over each fruitlet's voxels
// of the last level (tensor stride 2^(levels-1)), C = cfg.encoder_channels, levels = C.size().
// Each conv gathers over a kernel map of the level's coordinates; coordinates, hash tables and
// counts stay on the device, so a whole batch records into one stream.
#pragma once
#include <array>
#include <memory>
#include <vector>

#include "kernels/sparse/downsample.h"
#include "kernels/sparse/kernel_map.h"
#include "kernels/sparse/sparse_conv.h"
#include "kernels/sparse/voxel_pool.h"
#include "kernels/sparse/voxelize.h"
#include "pomona/matcher_config.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "runtime/tensor.h"
#include "runtime/weights.h"

namespace pomona {

// Fruitlets [f0, f1) of one encoder pass: their points and each level's voxel capacity.
struct EncoderChunk {
  size_t f0 = 0, f1 = 0;
  std::vector<uint64_t> caps;    // per level: an upper bound on the chunk's voxels
  std::vector<float> hi, lo;     // points, double split into float pairs (batch = local index)
  std::vector<uint32_t> rows;    // descriptor row of each fruitlet
};

class ShapeEncoder {
 public:
  // shape_encoder.stem, shape_encoder.blocks.<i>.down / .conv.
  static Result<ShapeEncoder> Load(std::shared_ptr<Context> ctx, const Weights& w, const MatcherConfig& cfg);
  uint32_t levels() const { return uint32_t(channels_.size()); }

  // Chunks of whole fruitlets, a new one before the points would exceed chunk_points. Points go
  // to the host's float64 shape normalisation first (as model.py).
  std::vector<EncoderChunk> Plan(const std::vector<const Cloud*>& clouds, const std::vector<uint32_t>& rows,
                                 uint64_t chunk_points) const;
  // Records the descriptor of clouds[i] into row rows[i] of desc [*, C.back()]. The chunks'
  // uploads go to `keep`, which must outlive the stream; run CheckStatus after it ran.
  Status Record(Stream& s, const std::vector<const Cloud*>& clouds, const std::vector<uint32_t>& rows, Buffer& desc,
                uint64_t chunk_points, std::vector<Tensor>& keep);
  // MatcherRunOptions::chunk_points on this context: `asked`, or the device's where it is 0.
  uint64_t ChunkPoints(uint64_t asked) const;
  // The hash tables' overflow flag of the last recorded run (zeroed by Record).
  // The hash tables' status, read back by the stream Record recorded into (after it ran).
  Status CheckStatus() const;

 private:
  // What one chunk runs on: its ops and buffers, grown to the largest chunk seen. The native
  // backend has one a pool thread (each takes whole chunks, every op inline: a chunk's
  // activations and kernel maps stay in that core's caches); Vulkan has one.
  struct Workspace {
    uint64_t points_cap = 0, feature_cap = 0;
    Voxelize voxelize;
    std::vector<Downsample> downsample;  // block i's output coordinates
    Tensor coords[2], tables[2];         // ping-pong between levels: level l in [l % 2]
    Tensor features[2];                  // conv input / output
    Tensor nbr, ones;                    // kernel map; the stem's input feature 1.0
    Tensor counts;                       // voxels per level (one slot each)
    std::shared_ptr<Buffer> status;      // the hash tables' overflow flags
    std::unique_ptr<Stream> stream;      // native chunk-parallel runs: this thread's chunks
  };
  Result<Workspace> NewWorkspace() const;
  // Grow-only: ops and buffers for per-level capacities caps.
  Status Reserve(Workspace& ws, const std::vector<uint64_t>& caps) const;
  // A chunk's inputs uploaded in the stream (into `keep`, which must outlive its run) and its ops.
  Status RecordChunk(Stream& s, Workspace& ws, const EncoderChunk& ch, Buffer& desc, std::vector<Tensor>& keep) const;
  // Native, several chunks: one host task in which each pool thread runs whole chunks.
  Status RecordParallel(Stream& s, std::vector<EncoderChunk> chunks, const std::vector<uint64_t>& caps, Buffer& desc);
  Status RunChunk(Workspace& ws, const EncoderChunk& ch, Buffer& desc, std::vector<KernelTiming>& timings) const;

  std::shared_ptr<Context> ctx_;
  std::vector<uint32_t> channels_;
  double voxel_size_ = 0.03;
  SparseConv stem_;
  std::vector<SparseConv> down_, conv_;  // block i: level i -> i + 1
  KernelMap map2_, map3_;
  VoxelPool pool_;
  std::vector<Workspace> spaces_;
  std::array<uint32_t, 4> status_words_{};  // the workspaces' status, read after the last run
  std::string parallel_failure_;            // a chunk-parallel run's first failure
};

}  // namespace pomona
