#include "kernels/sparse/conv_transpose.h"

namespace pomona {

namespace {
struct CtPush {
  uint32_t in_slot, out_slot;
  int32_t stride;
  static constexpr const char* kFields = "in_slot out_slot stride";
};
}  // namespace

Result<ConvTranspose> ConvTranspose::Create(std::shared_ptr<Context> ctx, uint32_t cin, uint32_t cout, bool relu) {
  if (cout % 4) return Fail("conv_transpose: Cout " + std::to_string(cout) + " is not a multiple of 4");
  ConvTranspose c;
  c.ctx_ = ctx;
  c.cin_ = cin;
  c.cout_ = cout;
  c.relu_ = relu;
  POMONA_ASSIGN(c.kernel_, Kernel::Create(ctx, KernelSpec::For<CtPush>("conv_transpose", 7, {c.wg_, cin, cout, relu ? 1u : 0u})));
  return c;
}

Status ConvTranspose::SetWeights(const std::vector<float>& W, const std::vector<float>& b) {
  if (W.size() != uint64_t{8} * cin_ * cout_ || b.size() != cout_)
    return Fail("conv_transpose: weights of " + std::to_string(W.size()) + "/" + std::to_string(b.size()) +
                " floats for [8, " + std::to_string(cin_) + ", " + std::to_string(cout_) + "]");
  POMONA_ASSIGN(w_, DeviceVector(ctx_, W));
  POMONA_ASSIGN(b_, DeviceVector(ctx_, b));
  return {};
}

Status ConvTranspose::Record(Stream& s, const Buffer& x, const SparseLevel& in, const SparseLevel& out_level,
                             Buffer& out) const {
  POMONA_TRY(CheckLevels(in, false, out_level, false, "conv_transpose"));
  const Buffer& in_coords = *in.coords;
  Buffer &counts = *in.counts, &out_coords = *out_level.coords;
  const uint32_t in_slot = in.slot, out_slot = out_level.slot;
  const uint64_t max_in = in.capacity;
  const int32_t out_stride = out_level.stride;
  if (s.native()) { RecordNative(s, x, in_coords, counts, in_slot, max_in, out_stride, out_slot, out, out_coords); return {}; }
  const CtPush push{in_slot, out_slot, out_stride};
  s.Dispatch(*kernel_, {x, in_coords, *w_, *b_, out, out_coords, counts}, push,
             GridFor(std::max<uint64_t>(max_in, 1) * (cout_ / 4), wg_), "conv_transpose");
  return {};
}

void ConvTranspose::Reference(const std::vector<float>& x, const std::vector<Coord>& in_coords, int32_t out_stride,
                              const std::vector<float>& W, const std::vector<float>& b, uint32_t cin, uint32_t cout,
                              bool relu, std::vector<float>& out, std::vector<Coord>& out_coords) {
  const uint64_t n = in_coords.size();
  out.assign(n * 8 * cout, 0.f);
  out_coords.resize(n * 8);
  for (uint64_t i = 0; i < n; ++i)
    for (uint32_t k = 0; k < 8; ++k) {
      const auto d = KernelOffset(k, 2);
      const Coord& c = in_coords[i];
      out_coords[i * 8 + k] = {c.b, c.x + d[0] * out_stride, c.y + d[1] * out_stride, c.z + d[2] * out_stride};
      for (uint32_t co = 0; co < cout; ++co) {
        double acc = b[co];
        for (uint32_t ci = 0; ci < cin; ++ci) acc += double(x[i * cin + ci]) * W[(uint64_t{k} * cin + ci) * cout + co];
        out[(i * 8 + k) * cout + co] = static_cast<float>(relu && acc < 0 ? 0.0 : acc);
      }
    }
}

}  // namespace pomona
