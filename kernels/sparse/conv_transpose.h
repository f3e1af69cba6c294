// ConvTranspose: MinkowskiEngine's generative transposed convolution with K=2, stride 2 (the
// decoder's upsampling). Every input voxel i < counts[in_slot] (tensor stride 2*S) spawns its
// 8 children c + offset_k * S (k = (dz*2+dy)*2+dx) as output rows i*8 + k with features
// act(b + W_k^T x[i]), W [8, Cin, Cout]; counts[out_slot] = 8 * counts[in_slot]. Children of
// distinct parents never coincide, so the output needs no hashing.
// Test and bench only: the decoder it belongs to (the shape encoder's pretraining) trains in
// PyTorch (tools/train); the op is kept, tested against it, for a decoder on the device.
#pragma once
#include "kernels/sparse/coord_hash.h"

namespace pomona {

class ConvTranspose {
 public:
  static Result<ConvTranspose> Create(std::shared_ptr<Context> ctx, uint32_t cin, uint32_t cout, bool relu);
  Status SetWeights(const std::vector<float>& W, const std::vector<float>& b);
  // in: the input level (its capacity max_in); out_level: the children (the same counts buffer,
  // stride S, coordinates of 8 * max_in rows) filled; out: 8 * max_in rows of cout floats.
  Status Record(Stream& s, const Buffer& x, const SparseLevel& in, const SparseLevel& out_level, Buffer& out) const;

  static void Reference(const std::vector<float>& x, const std::vector<Coord>& in_coords, int32_t out_stride,
                        const std::vector<float>& W, const std::vector<float>& b, uint32_t cin, uint32_t cout,
                        bool relu, std::vector<float>& out, std::vector<Coord>& out_coords);

 private:
  void RecordNative(Stream& s, const Buffer& x, const Buffer& in_coords, Buffer& counts, uint32_t in_slot, uint64_t max_in, int32_t out_stride, uint32_t out_slot, Buffer& out, Buffer& out_coords) const;
  bool relu_ = false;
  std::shared_ptr<Context> ctx_;
  std::shared_ptr<Kernel> kernel_;
  std::shared_ptr<Buffer> w_, b_;
  uint32_t cin_ = 0, cout_ = 0, wg_ = 64;
};

}  // namespace pomona
