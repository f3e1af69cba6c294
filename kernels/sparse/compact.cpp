#include "kernels/sparse/compact.h"

#include <algorithm>

namespace pomona {

namespace {
struct CompactPush {
  uint32_t in_slot, out_slot, n, nblocks;
  static constexpr const char* kFields = "in_slot out_slot n nblocks";
};
}  // namespace

Result<Compact> Compact::Create(std::shared_ptr<Context> ctx, uint32_t channels) {
  Compact c;
  c.ctx_ = ctx;
  c.channels_ = channels;
  POMONA_ASSIGN(c.sums_, Kernel::Create(ctx, KernelSpec::For<CompactPush>("compact", 8, {c.wg_, c.per_, 0, channels})));
  POMONA_ASSIGN(c.scan_, Kernel::Create(ctx, KernelSpec::For<CompactPush>("compact", 8, {c.wg_, c.per_, 1, channels})));
  POMONA_ASSIGN(c.scatter_, Kernel::Create(ctx, KernelSpec::For<CompactPush>("compact", 8, {c.wg_, c.per_, 2, channels})));
  POMONA_ASSIGN(auto d, Buffer::Create(ctx, 16));
  c.dummy_ = std::move(d);
  return c;
}

uint64_t Compact::BlockCount(uint64_t capacity) const {
  const uint64_t b = uint64_t{wg_} * per_;
  return std::max<uint64_t>(1, (capacity + b - 1) / b);
}

Status Compact::Record(Stream& s, const CompactArgs& a) const {
  if (s.native()) { RecordNative(s, a); return {}; }
  const uint32_t nb = static_cast<uint32_t>(BlockCount(a.capacity));
  const CompactPush push{a.in_slot, a.out_slot, a.n, nb};
  const Buffer& sf = channels_ && a.src_feat ? *a.src_feat : *dummy_;
  const Buffer& df = channels_ && a.dst_feat ? *a.dst_feat : *dummy_;
  std::initializer_list<BufferView> binds = {*a.flags, *a.blocks, *a.counts, *a.src_coords, *a.dst_coords, sf, df,
                                             *a.ranks};
  const Grid g = SplitGroups(nb);
  s.Dispatch(*sums_, binds, push, g, "compact_sums");
  s.Dispatch(*scan_, binds, push, 1, 1, 1, "compact_scan");
  s.Dispatch(*scatter_, binds, push, g, "compact_scatter");
  return {};
}

uint32_t Compact::Reference(const std::vector<uint32_t>& flags, const std::vector<Coord>& src_coords,
                            const std::vector<float>& src_feat, uint32_t channels, std::vector<Coord>& dst_coords,
                            std::vector<float>& dst_feat, std::vector<uint32_t>& ranks) {
  dst_coords.clear();
  dst_feat.clear();
  ranks.assign(flags.size(), kEmpty);
  uint32_t r = 0;
  for (size_t i = 0; i < flags.size(); ++i) {
    if (!flags[i]) continue;
    ranks[i] = r++;
    dst_coords.push_back(src_coords[i]);
    for (uint32_t c = 0; c < channels; ++c) dst_feat.push_back(src_feat[i * channels + c]);
  }
  return r;
}

}  // namespace pomona
