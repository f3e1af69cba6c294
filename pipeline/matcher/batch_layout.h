// The batch layout of Matcher::Run (matcher.h): the batch's pairs in chunks, each chunk's rows
// in the transformer's buffers, and the host's side of it (token counts, clouds, cache entries,
// box corners) and of the readback.
#pragma once
#include <cstdint>
#include <vector>

#include "pipeline/matcher/fruitlet_cache.h"
#include "pomona/matcher_config.h"
#include "runtime/result.h"

namespace pomona {
class ThreadPool;
}

namespace pomona {

// The pairs of a batch in chunks, each laid out with N rows per image, N the largest side's
// fruitlet count among the chunk's pairs: clusters have ~5 fruitlets and the model's T is 12,
// so the transformer's rows (and every gemm over them) follow the clusters, not T. Padded rows
// are masked as the model masks them, so the matches and the log assignment do not depend on
// the layout. Each chunk's slices start on 64-element boundaries (any device's view alignment).
struct Chunk {
  uint32_t tokens = 0;         // N
  std::vector<uint32_t> pairs;  // indices into the batch
  uint64_t row0 = 0;            // first token row (desc, corners)
  uint64_t count0 = 0, assign0 = 0, match0 = 0, score0 = 0;  // element offsets
  uint64_t act_row0 = 0;        // first row in the transformer's activations (within its wave)
  uint64_t rows() const { return uint64_t(pairs.size()) * 2 * tokens; }
};

// Consecutive chunks whose rows fit the activations together, each in its own rows of them
// (Chunk::act_row0): Matcher::Run records a wave's chunks as stream lanes, so that one barrier
// per step of the layers serves every chunk of the wave.
struct Wave {
  size_t first = 0, end = 0;  // chunks [first, end)
};

struct Layout {
  std::vector<Chunk> chunks;
  std::vector<Wave> waves;
  uint64_t rows = 0, counts = 0, assign = 0, matches = 0, scores = 0;  // elements of each buffer
  uint64_t act_rows = 0;  // the activations' rows a wave needs at most
};

// Pairs grouped by N (1..T), groups split into chunks of at most `chunk_pairs`, chunks in waves
// of at most wave_pairs * 2 * T activation rows (wave_pairs >= chunk_pairs; 0: chunk_pairs).
Layout PlanChunks(const std::vector<ClusterPairRef>& pairs, uint32_t T, uint32_t chunk_pairs, uint32_t wave_pairs = 0);

// The images (sides) of a batch, each once: a side is the same image wherever its clouds are the
// same objects in the same order (a batch's captures are). model.py's tokens and the first
// layer's self block read one image's fruitlets only, so Matcher::Run computes them once a
// side, in a layout of their own: the sides, smallest first, paired off two to a pair of
// `pairs` (PlanChunks lays those out), then each side's rows copied into every pair it is in.
struct Sides {
  std::vector<ClusterPairRef> pairs;   // the sides two at a time (the last one's b may be empty)
  std::vector<uint32_t> slot;          // per batch pair p and image g: 2 * (its side's pair) + side
  std::vector<uint64_t> row;           // per batch pair p and image g: its side's first row (Place)
  // The rows of `layout` (PlanChunks over `pairs`) each batch image's side starts at.
  void Place(const Layout& layout);
};
Sides PairSides(const std::vector<ClusterPairRef>& pairs);

// Token counts [2 per pair] in the chunks' layout (Chunk::count0).
std::vector<uint32_t> PairCounts(const std::vector<ClusterPairRef>& pairs, const Layout& L);

// The host side of a batch in the chunks' layout: token counts, each fruitlet's cloud, token
// row and cache entry, and the box corners [rows, corner_values] (zero padding; each cloud's
// computed once, in the cache). A cloud in several pairs is looked up in the cache once.
struct Inputs {
  std::vector<uint32_t> counts;
  std::vector<const Cloud*> clouds;
  std::vector<uint32_t> rows;
  std::vector<FruitletCache::Entry*> entries;
  std::vector<double> scales;  // each token's corner scale (1 / the image's RMS radius, or 1)
  std::vector<float> corners;
};

// The inputs of `pairs` in L's layout; refuses a side over T fruitlets or a fruitlet without points.
// `pool`: where the new clouds' corners are computed (null: on the calling thread).
Result<Inputs> GatherInputs(const std::vector<ClusterPairRef>& pairs, const Layout& L, const MatcherConfig& cfg,
                            FruitletCache& cache, ThreadPool* pool = nullptr);

// The pairs' matches, scores and (with_log_assign) log assignments from the chunks' outputs
// (the log assignment widened to the model's (T+1)^2 layout, invalid entries 0).
std::vector<PairMatches> ReadMatches(const std::vector<ClusterPairRef>& pairs, const Layout& L,
                                     const std::vector<int32_t>& m, const std::vector<float>& sc,
                                     const std::vector<float>& la, bool with_log_assign, uint64_t T);

}  // namespace pomona
