#include "kernels/sparse/coord_hash.h"

#include <algorithm>
#include "runtime/schedule.h"

namespace pomona {

Status CheckLevel(const SparseLevel& l, bool table, const char* op, const char* which) {
  if (!l.coords || !l.counts || (table && !l.table))
    return Fail(std::string(op) + ": the " + which + " level needs coordinates, counts" + (table ? " and a hash table" : ""));
  return {};
}

Status CheckLevels(const SparseLevel& in, bool in_table, const SparseLevel& out, bool out_table, const char* op) {
  POMONA_TRY(CheckLevel(in, in_table, op, "input"));
  POMONA_TRY(CheckLevel(out, out_table, op, "output"));
  if (in.counts != out.counts) return Fail(std::string(op) + ": the levels' counts must share one buffer");
  return {};
}

uint64_t HashCapacity(uint64_t n) {
  uint64_t c = 64;
  while (c < 2 * n) c <<= 1;
  return c;
}

std::array<int32_t, 3> KernelOffset(uint32_t k, uint32_t K) {
  const int32_t c = (K % 2 == 1) ? static_cast<int32_t>(K / 2) : 0;
  return {static_cast<int32_t>(k % K) - c, static_cast<int32_t>((k / K) % K) - c, static_cast<int32_t>(k / (K * K)) - c};
}

Coord Snap(const Coord& c, int32_t s) { return {c.b, c.x & ~(s - 1), c.y & ~(s - 1), c.z & ~(s - 1)}; }

namespace {
struct HashPush {
  uint32_t slot, nq, mask;
  static constexpr const char* kFields = "slot nq mask";
};
}  // namespace

Result<CoordHash> CoordHash::Create(std::shared_ptr<Context> ctx) {
  CoordHash h;
  h.ctx_ = ctx;
  const Launch launch = LaunchFor(*ctx, {h.wg_, h.per_});  // by device type
  h.wg_ = launch.wg, h.per_ = launch.per;
  POMONA_ASSIGN(h.insert_, Kernel::Create(ctx, KernelSpec::For<HashPush>("coord_hash", 6, {h.wg_, h.per_, 0, kMaxProbes})));
  POMONA_ASSIGN(h.lookup_, Kernel::Create(ctx, KernelSpec::For<HashPush>("coord_hash", 6, {h.wg_, h.per_, 1, kMaxProbes})));
  return h;
}


Status CoordHash::RecordInsert(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, Buffer& table,
                             const Buffer& status, uint64_t max_rows) const {
  if (s.native()) { RecordInsertNative(s, coords, counts, slot, table, status, max_rows); return {}; }
  s.Fill(table, kEmpty);
  const HashPush push{slot, 0, static_cast<uint32_t>(table.bytes() / 4 - 1)};
  s.Dispatch(*insert_, {coords, table, counts, coords, table, status}, push, GridFor(max_rows, wg_, per_), "coord_hash");
  return {};
}

Status CoordHash::RecordLookup(Stream& s, const Buffer& coords, const Buffer& counts, uint32_t slot, const Buffer& table,
                             const Buffer& queries, uint64_t nq, Buffer& out, const Buffer& status) const {
  if (s.native()) { RecordLookupNative(s, coords, counts, slot, table, queries, nq, out); return {}; }
  const HashPush push{slot, static_cast<uint32_t>(nq), static_cast<uint32_t>(table.bytes() / 4 - 1)};
  s.Dispatch(*lookup_, {coords, table, counts, queries, out, status}, push, GridFor(nq, wg_, per_), "coord_lookup");
  return {};
}

Result<std::unique_ptr<Buffer>> CoordHash::CreateStatus(std::shared_ptr<Context> ctx) {
  POMONA_ASSIGN(auto b, Buffer::Create(ctx, 16));
  POMONA_TRY(b->Fill(0));
  return b;
}

Status CoordHash::CheckStatus(const Buffer& status) {
  POMONA_ASSIGN(auto w, status.Read<uint32_t>(4));
  return CheckStatusWords(w.data());
}

Status CoordHash::CheckStatusWords(const uint32_t* w) {
  if (w[0] & 1u)
    return Fail("coordinate hash table overflow: more than " + std::to_string(kMaxProbes) +
                " probes (table too small for the voxels)");
  return {};
}

std::vector<uint32_t> CoordHash::ReferenceLookup(const std::vector<Coord>& coords, const std::vector<Coord>& queries) {
  std::unordered_map<Coord, uint32_t, CoordHasher> first;
  for (uint32_t i = 0; i < coords.size(); ++i) first.emplace(coords[i], i);
  std::vector<uint32_t> out(queries.size(), kEmpty);
  for (size_t q = 0; q < queries.size(); ++q) {
    auto it = first.find(queries[q]);
    if (it != first.end()) out[q] = it->second;
  }
  return out;
}

}  // namespace pomona
