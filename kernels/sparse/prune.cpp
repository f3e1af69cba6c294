#include "kernels/sparse/prune.h"

namespace pomona {

namespace {
struct PrunePush {
  uint32_t slot;
  static constexpr const char* kFields = "slot";
};
}  // namespace

Result<Prune> Prune::Create(std::shared_ptr<Context> ctx, uint32_t channels, uint64_t max_in) {
  Prune p;
  p.ctx_ = ctx;
  p.channels_ = channels;
  p.max_in_ = std::max<uint64_t>(max_in, 1);
  POMONA_ASSIGN(p.kernel_, Kernel::Create(ctx, KernelSpec::For<PrunePush>("prune", 5, {p.wg_, p.per_, channels})));
  POMONA_ASSIGN(auto c, Compact::Create(ctx, channels));
  p.compact_ = std::make_shared<Compact>(std::move(c));
  POMONA_ASSIGN(p.flags_, Buffer::Create(ctx, p.max_in_ * 4));
  POMONA_ASSIGN(p.ranks_, Buffer::Create(ctx, p.max_in_ * 4));
  POMONA_ASSIGN(p.blocks_, Buffer::Create(ctx, p.compact_->BlockCount(p.max_in_) * 4));
  return p;
}

Status Prune::SetWeights(const std::vector<float>& w, float c) {
  if (w.size() != channels_) return Fail("prune: classifier of " + std::to_string(w.size()) + " weights for C=" +
                                         std::to_string(channels_));
  std::vector<float> wc = w;
  wc.push_back(c);
  POMONA_ASSIGN(w_, DeviceVector(ctx_, wc));
  return {};
}

Status Prune::Record(Stream& s, const Buffer& x, const SparseLevel& in, const SparseLevel& out, Buffer& logits,
                     Buffer& out_feat) const {
  POMONA_TRY(CheckLevels(in, false, out, false, "prune"));
  const Buffer& coords = *in.coords;
  Buffer &counts = *in.counts, &out_coords = *out.coords;
  const uint32_t in_slot = in.slot, out_slot = out.slot;
  if (s.native()) {
    RecordClassifyNative(s, x, counts, in_slot, logits);
  } else {
    s.Dispatch(*kernel_, {x, *w_, logits, *flags_, counts}, PrunePush{in_slot}, GridFor(max_in_, wg_, per_), "prune_classify");
  }
  CompactArgs a;
  a.flags = flags_.get();
  a.counts = &counts;
  a.in_slot = in_slot;
  a.out_slot = out_slot;
  a.capacity = max_in_;
  a.src_coords = &coords;
  a.dst_coords = &out_coords;
  a.src_feat = &x;
  a.dst_feat = &out_feat;
  a.ranks = ranks_.get();
  a.blocks = blocks_.get();
  POMONA_TRY(compact_->Record(s, a));
  return {};
}

uint32_t Prune::Reference(const std::vector<float>& x, const std::vector<Coord>& coords, const std::vector<float>& w,
                          float c, std::vector<float>& logits, std::vector<Coord>& out_coords,
                          std::vector<float>& out_feat) {
  const uint32_t C = static_cast<uint32_t>(w.size());
  logits.resize(coords.size());
  std::vector<uint32_t> flags(coords.size()), ranks;
  for (size_t i = 0; i < coords.size(); ++i) {
    double acc = c;
    for (uint32_t k = 0; k < C; ++k) acc += double(w[k]) * x[i * C + k];
    logits[i] = static_cast<float>(acc);
    flags[i] = logits[i] >= 0.f;
  }
  return Compact::Reference(flags, coords, x, C, out_coords, out_feat, ranks);
}

}  // namespace pomona
