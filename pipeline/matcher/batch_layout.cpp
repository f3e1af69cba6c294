#include "pipeline/matcher/batch_layout.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "pipeline/matcher/pca_geometry.h"
#include "runtime/thread_pool.h"

namespace pomona {

namespace {

uint64_t Up64(uint64_t n) { return (n + 63) / 64 * 64; }

// RMS distance of an image's points from its origin (model.py image_scale); 1 for no points.
double ImageScale(const std::vector<const Cloud*>& side) {
  double ss = 0;
  size_t n = 0;
  for (const Cloud* c : side)
    for (const auto& q : *c) ss += double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2], ++n;
  const double s = n ? std::sqrt(ss / double(n)) : 0.0;
  return s > 0 ? s : 1.0;
}

}  // namespace

Layout PlanChunks(const std::vector<ClusterPairRef>& pairs, uint32_t T, uint32_t chunk_pairs, uint32_t wave_pairs) {
  std::vector<std::vector<uint32_t>> by_n(T + 1);
  for (uint32_t p = 0; p < pairs.size(); ++p) {
    const size_t n = std::max<size_t>({1, pairs[p].a.size(), pairs[p].b.size()});
    by_n[std::min<size_t>(n, T)].push_back(p);  // over T: refused by GatherInputs
  }
  Layout L;
  for (uint32_t n = 1; n <= T; ++n)
    for (size_t i = 0; i < by_n[n].size(); i += chunk_pairs) {
      Chunk c;
      c.tokens = n;
      c.pairs.assign(by_n[n].begin() + i, by_n[n].begin() + std::min(by_n[n].size(), i + chunk_pairs));
      const uint64_t np = c.pairs.size(), n1 = n + 1;
      c.row0 = L.rows, c.count0 = L.counts, c.assign0 = L.assign, c.match0 = L.matches, c.score0 = L.scores;
      L.rows += Up64(c.rows());
      L.counts += Up64(np * 2);
      L.assign += Up64(np * n1 * n1);
      L.matches += Up64(np * 2 * n);
      L.scores += Up64(np * n);
      L.chunks.push_back(std::move(c));
    }
  const uint64_t cap = Up64(uint64_t{std::max(chunk_pairs, wave_pairs)} * 2 * T);
  for (size_t i = 0; i < L.chunks.size();) {
    Wave w{i, i};
    uint64_t rows = 0;
    while (w.end < L.chunks.size() && (w.end == i || rows + Up64(L.chunks[w.end].rows()) <= cap)) {
      L.chunks[w.end].act_row0 = rows;
      rows += Up64(L.chunks[w.end].rows());
      ++w.end;
    }
    L.act_rows = std::max(L.act_rows, rows);
    L.waves.push_back(w);
    i = w.end;
  }
  return L;
}

Sides PairSides(const std::vector<ClusterPairRef>& pairs) {
  std::map<std::vector<const Cloud*>, uint32_t> index;  // a side's clouds -> its number
  std::vector<const std::vector<const Cloud*>*> sides;
  std::vector<uint32_t> side_of(pairs.size() * 2);
  for (size_t p = 0; p < pairs.size(); ++p)
    for (int g = 0; g < 2; ++g) {
      const auto& side = g ? pairs[p].b : pairs[p].a;
      auto [it, fresh] = index.try_emplace(side, uint32_t(sides.size()));
      if (fresh) sides.push_back(&side);
      side_of[p * 2 + g] = it->second;
    }
  // Smallest first, so that a pair of sides pads little (ties in first-seen order).
  std::vector<uint32_t> order(sides.size());
  for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](uint32_t x, uint32_t y) { return sides[x]->size() < sides[y]->size(); });
  Sides S;
  std::vector<uint32_t> slot_of(sides.size());
  for (size_t i = 0; i < order.size(); i += 2) {
    ClusterPairRef fake;
    fake.a = *sides[order[i]];
    slot_of[order[i]] = uint32_t(i);
    if (i + 1 < order.size()) {
      fake.b = *sides[order[i + 1]];
      slot_of[order[i + 1]] = uint32_t(i + 1);
    }
    S.pairs.push_back(std::move(fake));
  }
  S.slot.resize(side_of.size());
  for (size_t k = 0; k < side_of.size(); ++k) S.slot[k] = slot_of[side_of[k]];
  return S;
}

void Sides::Place(const Layout& layout) {
  std::vector<uint64_t> slot_row(pairs.size() * 2, 0);
  for (const Chunk& ch : layout.chunks)
    for (uint32_t q = 0; q < ch.pairs.size(); ++q)
      for (uint32_t g = 0; g < 2; ++g) slot_row[uint64_t{ch.pairs[q]} * 2 + g] = ch.row0 + (uint64_t{q} * 2 + g) * ch.tokens;
  row.resize(slot.size());
  for (size_t k = 0; k < slot.size(); ++k) row[k] = slot_row[slot[k]];
}

std::vector<uint32_t> PairCounts(const std::vector<ClusterPairRef>& pairs, const Layout& L) {
  std::vector<uint32_t> counts(L.counts, 0);
  for (const Chunk& ch : L.chunks)
    for (uint32_t q = 0; q < ch.pairs.size(); ++q) {
      counts[ch.count0 + q * 2] = uint32_t(pairs[ch.pairs[q]].a.size());
      counts[ch.count0 + q * 2 + 1] = uint32_t(pairs[ch.pairs[q]].b.size());
    }
  return counts;
}

Result<Inputs> GatherInputs(const std::vector<ClusterPairRef>& pairs, const Layout& L, const MatcherConfig& cfg,
                            FruitletCache& cache, ThreadPool* pool) {
  const uint32_t T = cfg.max_tokens, nc = cfg.corner_values();
  Inputs in;
  in.counts.assign(L.counts, 0);
  in.corners.assign(L.rows * nc, 0.f);
  std::unordered_map<const Cloud*, FruitletCache::Entry*> seen;  // each cloud hashed once
  std::vector<std::pair<const Cloud*, FruitletCache::Entry*>> todo;  // corners to compute
  std::unordered_set<const FruitletCache::Entry*> queued;
  for (const Chunk& ch : L.chunks)
    for (uint32_t q = 0; q < ch.pairs.size(); ++q)
      for (int g = 0; g < 2; ++g) {
        const uint32_t p = ch.pairs[q];
        const auto& side = g ? pairs[p].b : pairs[p].a;
        if (side.size() > T) return Fail("pair " + std::to_string(p) + " has more than " + std::to_string(T) + " fruitlets");
        in.counts[ch.count0 + q * 2 + g] = uint32_t(side.size());
        const double inv_scale = cfg.pos_norm_rms ? 1.0 / ImageScale(side) : 1.0;
        for (uint32_t t = 0; t < side.size(); ++t) {
          if (side[t]->empty()) return Fail("pair " + std::to_string(p) + ": fruitlet without points");
          const uint64_t row = ch.row0 + (q * 2 + g) * ch.tokens + t;
          auto [it, fresh] = seen.try_emplace(side[t], nullptr);
          if (fresh) it->second = &cache.Get(*side[t]);
          FruitletCache::Entry& e = *it->second;
          in.clouds.push_back(side[t]);
          in.rows.push_back(uint32_t(row));
          in.entries.push_back(&e);
          // Equal clouds at two addresses share an entry: queued once.
          if (cfg.use_pos && e.corners.empty() && queued.insert(&e).second) todo.push_back({side[t], &e});
          in.scales.push_back(inv_scale);
        }
      }
  if (!cfg.use_pos) return in;
  // The clouds new to the cache get their box corners (a PCA frame each) on the pool's threads.
  auto corners = [&](uint64_t i0, uint64_t i1) {
    for (uint64_t i = i0; i < i1; ++i)
      for (double v : PositionCorners(*todo[i].first, cfg.pos_box)) todo[i].second->corners.push_back(float(v));
  };
  if (pool) pool->ParallelFor(todo.size(), 8, corners);
  else corners(0, todo.size());
  for (size_t i = 0; i < in.rows.size(); ++i)
    for (uint32_t k = 0; k < nc; ++k)
      in.corners[uint64_t{in.rows[i]} * nc + k] = float(in.entries[i]->corners[k] * in.scales[i]);
  return in;
}

std::vector<PairMatches> ReadMatches(const std::vector<ClusterPairRef>& pairs, const Layout& L,
                                     const std::vector<int32_t>& m, const std::vector<float>& sc,
                                     const std::vector<float>& la, bool with_log_assign, uint64_t T) {
  const uint64_t T1 = T + 1;
  std::vector<PairMatches> out(pairs.size());
  for (const Chunk& ch : L.chunks)
    for (uint64_t q = 0; q < ch.pairs.size(); ++q) {
      const uint64_t N = ch.tokens, N1 = N + 1;
      PairMatches& r = out[ch.pairs[q]];
      const uint64_t na = pairs[ch.pairs[q]].a.size(), nb = pairs[ch.pairs[q]].b.size();
      const auto m0 = m.begin() + ch.match0 + q * 2 * N, m1 = m0 + N;
      const auto s0 = sc.begin() + ch.score0 + q * N;
      r.m0.assign(m0, m0 + na);
      r.m1.assign(m1, m1 + nb);
      r.scores0.assign(s0, s0 + na);
      if (!with_log_assign) continue;
      r.log_assign.assign(T1 * T1, 0.f);
      const float* P = la.data() + ch.assign0 + q * N1 * N1;
      for (uint64_t i = 0; i <= N; ++i)
        for (uint64_t j = 0; j <= N; ++j) r.log_assign[(i < N ? i : T) * T1 + (j < N ? j : T)] = P[i * N1 + j];
    }
  return out;
}

}  // namespace pomona
