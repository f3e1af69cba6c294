// Matcher: the paper's modules (shape_encoder.h, positional_encoder.h, transformer_layer.h,
// match_assignment.h) composed as tools/train/model.py's FruitletMatcher, over a batch of pairs.
#include "pomona/matcher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <thread>

#include "pipeline/matcher/batch_layout.h"
#include "pipeline/matcher/fruitlet_cache.h"
#include "pipeline/matcher/host_assignment.h"
#include "pipeline/matcher/match_assignment.h"
#include "pipeline/matcher/positional_encoder.h"
#include "pipeline/matcher/shape_encoder.h"
#include "pipeline/matcher/transformer_layer.h"
#include "runtime/ms_since.h"
#include "runtime/upload_batch.h"

namespace pomona {

namespace {

// MatcherRunOptions::chunk_pairs 0: the native backend's chunk, and every device's wave.
constexpr uint32_t kNativeChunkPairs = 32, kWavePairs = 512;

// The pairs with every cloud turned about the vertical by deg (model.py turned_about_z: in
// double, rounded to float; 0 deg gives the clouds unchanged, and so their cache entries).
std::vector<ClusterPair> TurnedAboutZ(const std::vector<ClusterPair>& pairs, double deg) {
  const double a = deg * (M_PI / 180.0), c = std::cos(a), s = std::sin(a);
  auto turn = [&](const std::vector<Cloud>& clouds) {
    std::vector<Cloud> out(clouds);
    for (Cloud& cl : out)
      for (auto& p : cl) {
        const double x = p[0], y = p[1];
        p[0] = float(c * x - s * y);
        p[1] = float(s * x + c * y);
      }
    return out;
  };
  std::vector<ClusterPair> out;
  out.reserve(pairs.size());
  for (const auto& q : pairs) out.push_back({turn(q.a), turn(q.b)});
  return out;
}

std::vector<ClusterPairRef> RefsOf(const std::vector<ClusterPair>& pairs) {
  std::vector<ClusterPairRef> refs(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    for (const Cloud& c : pairs[i].a) refs[i].a.push_back(&c);
    for (const Cloud& c : pairs[i].b) refs[i].b.push_back(&c);
  }
  return refs;
}

}  // namespace

// tools/train/model.py FruitletMatcher: the modules, and the activations of one chunk of pairs.
struct Matcher::FruitletMatcher {
  std::shared_ptr<Context> ctx;
  MatcherConfig cfg;
  std::optional<ShapeEncoder> shape_encoder;
  std::optional<Linear> shape_proj;
  std::optional<PositionalEncoder> positional_encoder;
  std::vector<TransformerLayer> layers;
  std::optional<MatchAssignment> match_assignment;  // the last layer's head
  std::shared_ptr<const BlockKernels> kernels;
  // Grow-only: a wave's rows (batch_layout.h).
  uint64_t act_rows = 0;
  Tensor tokens, projected;
  BlockActivations act;
  FruitletCache cache;
  MatcherStats stats;

  Status Reserve(uint64_t rows) {
    if (rows <= act_rows) return {};
    act_rows = rows;
    POMONA_ASSIGN(tokens, Tensor::Create(ctx, DType::kF32, {rows, cfg.d_model}));
    POMONA_ASSIGN(act, BlockActivations::Create(ctx, rows, cfg));
    POMONA_ASSIGN(projected, Tensor::Create(ctx, DType::kF32, {rows, cfg.d_model + 1}));
    return {};
  }

  // The cache's shape descriptors on the device, row FruitletCache::Entry::row (grow-only).
  Tensor descriptors;

  // Records into `s` the shape descriptors of the fruitlets whose cache entry has none, each
  // distinct cloud once, into new rows of `descriptors`.
  Status EncodeMissing(Stream& s, const Inputs& in, const MatcherRunOptions& o, std::vector<Tensor>& keep) {
    std::vector<const Cloud*> clouds;
    std::vector<uint32_t> rows;
    for (size_t i = 0; i < in.clouds.size(); ++i) {
      FruitletCache::Entry* e = in.entries[i];
      if (e->row >= 0) continue;
      cache.GiveRow(*e);
      clouds.push_back(in.clouds[i]);
      rows.push_back(uint32_t(e->row));
    }
    stats.fruitlets_reused += in.clouds.size() - clouds.size();
    if (clouds.empty()) return {};
    POMONA_TRY(GrowDescriptors(s, cache.rows()));
    POMONA_TRY(shape_encoder->Record(s, clouds, rows, descriptors.buffer(), o.chunk_points, keep));
    stats.fruitlets_encoded += clouds.size();
    return {};
  }

  // At least `rows` rows of descriptors, the ones before copied over in the stream.
  Status GrowDescriptors(Stream& s, uint64_t rows) {
    const uint64_t have = descriptors.empty() ? 0 : descriptors.dim(0);
    if (rows <= have) return {};
    const uint64_t n = std::min<uint64_t>(cache.capacity(), std::max<uint64_t>({rows, 2 * have, 256}));
    POMONA_ASSIGN(auto grown, Tensor::Create(ctx, DType::kF32, {n, cfg.shape_dim}));
    if (have) {
      s.Copy(descriptors.buffer(), descriptors.offset(), grown.buffer(), grown.offset(), descriptors.bytes());
      s.Keep(std::make_shared<Tensor>(descriptors));
    }
    descriptors = std::move(grown);
    return {};
  }

  // Records the copy of each fruitlet's cached descriptor into its token row of desc (rows
  // without a fruitlet zero).
  void PlaceDescriptors(Stream& s, const Inputs& in, Tensor& desc) {
    const uint64_t row_bytes = uint64_t{cfg.shape_dim} * sizeof(float);
    std::vector<Stream::CopyRegion> regions(in.clouds.size());
    for (size_t i = 0; i < in.clouds.size(); ++i)
      regions[i] = {descriptors.offset() + uint64_t(in.entries[i]->row) * row_bytes,
                    desc.offset() + uint64_t{in.rows[i]} * row_bytes, row_bytes};
    s.Fill(desc.buffer(), 0);
    s.Copy(descriptors.buffer(), desc.buffer(), regions);
  }

  // Shape descriptors [clouds, shape_dim] of `clouds`, in one encoder stream of their own.
  Result<std::vector<float>> Encode(const std::vector<const Cloud*>& clouds, const MatcherRunOptions& o,
                                    std::vector<KernelTiming>& timings) {
    std::vector<uint32_t> rows(clouds.size());
    for (uint32_t i = 0; i < rows.size(); ++i) rows[i] = i;
    std::vector<Tensor> keep;  // uploads of the stream, until it ran
    POMONA_ASSIGN(auto desc, Tensor::Create(ctx, DType::kF32, {clouds.size(), cfg.shape_dim}));
    POMONA_ASSIGN(auto s, Stream::Create(ctx, {.timestamps = o.timestamps, .max_timestamps = 16384}));
    POMONA_TRY(shape_encoder->Record(*s, clouds, rows, desc.buffer(), o.chunk_points, keep));
    std::vector<float> out;
    POMONA_TRY(desc.Download(*s, out));
    CountStream(*s);
    POMONA_TRY(s->Run());
    POMONA_TRY(shape_encoder->CheckStatus());
    for (const auto& t : s->timings()) timings.push_back(t);
    return out;
  }

  void CountStream(const Stream& s) {
    const auto c = s.counters();
    stats.streams += 1;
    stats.dispatches += c.dispatches;
    stats.barriers += c.barriers;
    stats.commands += c.dispatches + c.copies + c.fills;
    stats.staged_bytes += c.staged_bytes;
  }

  // model.py FruitletMatcher.tokens: x = shape_proj(d_i) + p_i.
  Status Tokens(Stream& s, BufferView desc, BufferView corners, Tensor& x, BlockActivations& a, uint64_t M) {
    if (shape_proj) POMONA_TRY(shape_proj->Record(s, desc, x, M));
    if (!positional_encoder) return {};
    POMONA_TRY(positional_encoder->Record(s, corners, a.hidden, shape_proj ? a.update : x, M));
    if (shape_proj) POMONA_TRY(kernels->add.Record(s, x, a.update, x, M * cfg.d_model));
    return {};
  }
};

Matcher::~Matcher() = default;

MatcherStats Matcher::stats() const {
  MatcherStats s = model_->stats;
  s.context_submits = model_->ctx->submits();
  s.context_waits = model_->ctx->host_waits();
  return s;
}
void Matcher::ClearCache() { model_->cache.Clear(); }
void Matcher::SetCacheCapacity(size_t fruitlets) {
  const uint64_t binding = model_->ctx->storage_range() / (uint64_t{cfg_.shape_dim} * sizeof(float));
  // One pair's fruitlets always fit: a slice is at least one pair.
  model_->cache = FruitletCache(size_t(std::max<uint64_t>(2 * cfg_.max_tokens, std::min<uint64_t>(fruitlets, binding))));
}
size_t Matcher::cache_capacity() const { return model_->cache.capacity(); }

Result<std::unique_ptr<Matcher>> Matcher::Load(std::shared_ptr<Context> ctx, const std::string& path,
                                               const MatcherConfig* cfg) {
  POMONA_ASSIGN(auto w, Weights::Open(path));
  MatcherConfig c = cfg ? *cfg : MatcherConfig{};
  auto it = w->metadata().find("model_card");
  if (!cfg && it != w->metadata().end()) {
    POMONA_ASSIGN(c, ConfigFromModelCard(it->second));
  }
  auto r = FromWeights(ctx, *w, c);
  if (!r.ok()) return Fail(path + ": " + r.error());
  return r;
}

Result<std::unique_ptr<Matcher>> Matcher::FromWeights(std::shared_ptr<Context> ctx, const Weights& w,
                                                      const MatcherConfig& cfg) {
  if (cfg.encoder_channels.size() < 2) return Fail("config: encoder_channels must have at least 2 entries");
  if (cfg.encoder_channels.back() != cfg.shape_dim) return Fail("config: last encoder channel != shape_dim");
  // Every weight's upload in one submission (runtime/upload_batch.h).
  UploadBatch uploads(ctx);
  std::unique_ptr<Matcher> m(new Matcher());
  m->cfg_ = cfg;
  m->model_ = std::make_unique<FruitletMatcher>();
  FruitletMatcher& fm = *m->model_;
  fm.ctx = ctx;
  fm.cfg = cfg;
  // On the native backend the shape encoder loads on a thread of its own beside the rest (its
  // weights' conversion and packing are about half the load); Vulkan uploads stay on this one.
  std::optional<Result<ShapeEncoder>> encoder;
  std::thread encoder_loader;
  if (cfg.use_shape) {
    if (ctx->native())
      encoder_loader = std::thread([&] { encoder.emplace(ShapeEncoder::Load(ctx, w, cfg)); });
    else
      encoder.emplace(ShapeEncoder::Load(ctx, w, cfg));
    POMONA_ASSIGN(fm.shape_proj, Linear::Load(ctx, w, "shape_proj", cfg.shape_dim, cfg.d_model));
  }
  struct Join {
    std::thread& t;
    ~Join() {
      if (t.joinable()) t.join();
    }
  } join{encoder_loader};
  if (cfg.use_pos) {
    POMONA_ASSIGN(fm.positional_encoder, PositionalEncoder::Load(ctx, w, cfg));
  }
  POMONA_ASSIGN(fm.kernels, BlockKernels::Create(ctx, cfg));
  for (uint32_t l = 0; l < cfg.n_layers; ++l) {
    POMONA_ASSIGN(auto layer, TransformerLayer::Load(ctx, w, "layers." + std::to_string(l), cfg, fm.kernels));
    fm.layers.push_back(std::move(layer));
  }
  const std::string head = "match_assignment." + std::to_string(cfg.n_layers - 1);
  POMONA_ASSIGN(fm.match_assignment, MatchAssignment::Load(ctx, w, head, cfg));
  if (encoder_loader.joinable()) encoder_loader.join();
  if (encoder) {
    POMONA_ASSIGN(fm.shape_encoder, std::move(*encoder));
  }
  // The descriptor cache binds whole as one storage buffer (the encoder's pooling writes it).
  m->SetCacheCapacity(FruitletCache::kDefaultCapacity);
  POMONA_TRY(uploads.Finish());
  return m;
}

Result<std::vector<float>> Matcher::ShapeDescriptors(const std::vector<Cloud>& clouds, const MatcherRunOptions& o) {
  FruitletMatcher& fm = *model_;
  if (!fm.shape_encoder) return Fail("this model has no shape encoder (use_shape = false)");
  std::vector<const Cloud*> cp;
  for (const auto& c : clouds) cp.push_back(&c);
  timings_.clear();
  return fm.Encode(cp, o, timings_);
}

// The forward pass (model.py FruitletMatcher.forward with the last layer's head).
// config.view_rotations_deg: the log assignments of the pairs as seen from each heading,
// averaged (in the views' order, as evaluate.py view_candidates), then the assignment rule.
Result<std::vector<PairMatches>> Matcher::Run(const std::vector<ClusterPair>& pairs, const MatcherRunOptions& o) {
  timings_.clear();
  const auto& views = cfg_.view_rotations_deg;
  model_->stats.pairs += pairs.size();  // a pair is one pair, whatever its views
  if (OneView()) return RunView(RefsOf(pairs), o);
  MatcherRunOptions vo = o;
  vo.log_assign = true;
  std::vector<PairMatches> mean;
  for (size_t v = 0; v < views.size(); ++v) {
    POMONA_ASSIGN(auto r, RunView(RefsOf(TurnedAboutZ(pairs, views[v])), vo));
    if (v == 0) {
      mean = std::move(r);
      continue;
    }
    for (size_t q = 0; q < r.size(); ++q)
      for (size_t k = 0; k < r[q].log_assign.size(); ++k) mean[q].log_assign[k] += r[q].log_assign[k];
  }
  const uint64_t T = cfg_.max_tokens;
  for (auto& r : mean) {
    for (float& x : r.log_assign) x /= float(views.size());
    if (cfg_.optimal_assignment)
      OptimalMatches(r, T, cfg_.threshold);
    else
      MutualMatches(r, T, cfg_.threshold);
    if (!o.log_assign) r.log_assign.clear();
  }
  return mean;
}

bool Matcher::OneView() const {
  const auto& views = cfg_.view_rotations_deg;
  return views.size() < 2 && (views.empty() || views[0] == 0.0);
}

Result<std::vector<PairMatches>> Matcher::Run(const std::vector<ClusterPairRef>& pairs, const MatcherRunOptions& o) {
  if (OneView()) {
    timings_.clear();
    model_->stats.pairs += pairs.size();
    return RunView(pairs, o);
  }
  // Turned views need clouds of their own: the pairs by value.
  std::vector<ClusterPair> copies(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    for (const Cloud* c : pairs[i].a) copies[i].a.push_back(*c);
    for (const Cloud* c : pairs[i].b) copies[i].b.push_back(*c);
  }
  return Run(copies, o);
}

// One view: the forward pass for chunks of pairs in one stream and one readback.
Result<std::vector<PairMatches>> Matcher::RunView(const std::vector<ClusterPairRef>& pairs, const MatcherRunOptions& o) {
  FruitletMatcher& fm = *model_;
  const uint64_t P = pairs.size(), T = cfg_.max_tokens;
  if (!P) return std::vector<PairMatches>{};
  using Clock = std::chrono::steady_clock;
  // Every fruitlet of one stream has a row in the device's descriptor cache: more pairs than it
  // holds run as slices.
  const uint64_t slice = std::max<uint64_t>(1, fm.cache.capacity() / (2 * T));
  if (P > slice) {
    std::vector<PairMatches> out;
    for (uint64_t p0 = 0; p0 < P; p0 += slice) {
      const std::vector<ClusterPairRef> part(pairs.begin() + p0, pairs.begin() + std::min(P, p0 + slice));
      POMONA_ASSIGN(auto r, RunView(part, o));
      for (auto& x : r) out.push_back(std::move(x));
    }
    return out;
  }
  const auto t_host = Clock::now();
  fm.cache.MakeRoom(P * 2 * T);
  const uint32_t asked = o.chunk_pairs ? o.chunk_pairs : fm.ctx->native() ? kNativeChunkPairs : kWavePairs;
  const uint32_t cp = uint32_t(std::max<uint64_t>(1, std::min<uint64_t>(asked, P)));
  const uint32_t wave = std::max(cp, kWavePairs);
  const Layout L = PlanChunks(pairs, uint32_t(T), cp, wave);
  // Each image once (batch_layout.h Sides): its tokens and the first layer's self block.
  Sides sides = PairSides(pairs);
  const Layout LS = PlanChunks(sides.pairs, uint32_t(T), cp, wave);
  sides.Place(LS);
  POMONA_ASSIGN(auto in, GatherInputs(sides.pairs, LS, cfg_, fm.cache, fm.ctx->native() ? &fm.ctx->pool() : nullptr));
  const std::vector<uint32_t> pair_counts = PairCounts(pairs, L);
  fm.stats.host_ms += MsSince(t_host);
  const auto t_record = Clock::now();
  // Rows handed out below hold descriptors only once the stream ran: forget them otherwise.
  struct ForgetUnlessRan {
    FruitletCache& cache;
    bool ran = false;
    ~ForgetUnlessRan() {
      if (!ran) cache.Clear();
    }
  } forget{fm.cache};
  // One stream: the shape encoder for the fruitlets the cache lacks, the descriptors placed in
  // the sides' layout on the device, the inputs' uploads, the sides' first stage, every pair
  // chunk's layers and the outputs' readback: one submit and one wait.
  // The buffers it uses come first, so that they outlive it (its destructor waits for its work).
  std::vector<Tensor> keep;  // the encoder's uploads
  const uint64_t d = cfg_.d_model, row_bytes = d * sizeof(float);
  POMONA_ASSIGN(auto desc, Tensor::Create(fm.ctx, DType::kF32, {LS.rows, cfg_.shape_dim}));
  POMONA_ASSIGN(auto corners, Tensor::Create(fm.ctx, DType::kF32, {LS.rows, cfg_.corner_values()}));
  POMONA_ASSIGN(auto side_counts, Tensor::Create(fm.ctx, DType::kU32, {in.counts.size()}));
  POMONA_ASSIGN(auto side_tokens, Tensor::Create(fm.ctx, DType::kF32, {LS.rows, d}));
  POMONA_ASSIGN(auto zeros, Tensor::Create(fm.ctx, DType::kF32, {T, d}));  // a pair's padded rows
  POMONA_ASSIGN(auto counts, Tensor::Create(fm.ctx, DType::kU32, {pair_counts.size()}));
  POMONA_ASSIGN(auto log_assign, Tensor::Create(fm.ctx, DType::kF32, {L.assign}));
  POMONA_ASSIGN(auto matches, Tensor::Create(fm.ctx, DType::kI32, {L.matches}));
  POMONA_ASSIGN(auto scores, Tensor::Create(fm.ctx, DType::kF32, {L.scores}));
  POMONA_TRY(fm.Reserve(std::max(L.act_rows, LS.act_rows)));
  POMONA_ASSIGN(auto s, Stream::Create(fm.ctx, {.timestamps = o.timestamps, .max_timestamps = 16384}));
  const uint64_t encoded = fm.stats.fruitlets_encoded;
  if (fm.shape_encoder) {
    s->Phase("encoder");
    POMONA_TRY(fm.EncodeMissing(*s, in, o, keep));
    fm.PlaceDescriptors(*s, in, desc);
    // The pairs' further tokens of the same images: served by their side's.
    uint64_t tokens = 0;
    for (uint32_t n : pair_counts) tokens += n;
    fm.stats.fruitlets_reused += tokens - in.clouds.size();
  }
  s->Phase("transformer");
  POMONA_TRY(corners.Upload(*s, in.corners));
  POMONA_TRY(side_counts.Upload(*s, in.counts));
  POMONA_TRY(counts.Upload(*s, pair_counts));
  s->Fill(zeros.buffer(), 0);
  // Each wave's chunks as lanes in their own rows of the activations: their steps interleave,
  // one barrier a step for the wave (runtime/stream.h); record(chunk) records one chunk's steps.
  auto in_lanes = [&](const Layout& layout, auto&& record) -> Status {
    for (const Wave& w : layout.waves) {
      s->BeginLanes();
      for (size_t c = w.first; c < w.end; ++c) {
        s->NextLane();
        POMONA_TRY(record(layout.chunks[c]));
      }
      s->EndLanes();
    }
    return {};
  };
  // First the sides: tokens (model.py FruitletMatcher.tokens) and the first layer's self block,
  // into side_tokens.
  POMONA_TRY(in_lanes(LS, [&](const Chunk& ch) -> Status {
    const uint32_t np = uint32_t(ch.pairs.size()), N = ch.tokens;
    const uint64_t M = ch.rows();
    Tensor x = side_tokens.Rows(ch.row0, M);
    BlockActivations a = fm.act.Rows(ch.act_row0, M);
    POMONA_TRY(fm.Tokens(*s, desc.Rows(ch.row0, M), corners.Rows(ch.row0, M), x, a, M));
    if (fm.layers.empty()) return {};
    return fm.layers[0].self_block().Record(*s, x, a, side_counts.Rows(ch.count0, np * 2), np, N, M);
  }));
  // Then the pairs: each image's rows copied from its side (zeros past its fruitlets: masked, as
  // the model masks padding), the first layer's cross block, the further layers, the head.
  POMONA_TRY(in_lanes(L, [&](const Chunk& ch) -> Status {
    const uint32_t np = uint32_t(ch.pairs.size()), N = ch.tokens;
    const uint64_t M = ch.rows(), N1 = N + 1;
    const Tensor cnt = counts.Rows(ch.count0, np * 2);
    Tensor x = fm.tokens.Rows(ch.act_row0, M), projected = fm.projected.Rows(ch.act_row0, M);
    BlockActivations a = fm.act.Rows(ch.act_row0, M);
    std::vector<Stream::CopyRegion> from_sides, padding;
    for (uint32_t q = 0; q < np; ++q)
      for (uint32_t g = 0; g < 2; ++g) {
        const uint64_t k = uint64_t{ch.pairs[q]} * 2 + g, n = pair_counts[ch.count0 + q * 2 + g];
        const uint64_t at = x.offset() + (uint64_t{q} * 2 + g) * N * row_bytes;
        from_sides.push_back({side_tokens.offset() + sides.row[k] * row_bytes, at, n * row_bytes});
        padding.push_back({zeros.offset(), at + n * row_bytes, (N - n) * row_bytes});
      }
    s->Copy(side_tokens.buffer(), x.buffer(), from_sides);
    s->Copy(zeros.buffer(), x.buffer(), padding);
    if (!fm.layers.empty()) POMONA_TRY(fm.layers[0].cross_block().Record(*s, x, a, cnt, np, N, M));
    for (size_t l = 1; l < fm.layers.size(); ++l) POMONA_TRY(fm.layers[l].Record(*s, x, a, cnt, np, N, M));
    return fm.match_assignment->Record(*s, x, projected, cnt, log_assign.Rows(ch.assign0, np * N1 * N1),
                                       matches.Rows(ch.match0, np * 2 * N), scores.Rows(ch.score0, np * N), np, N, M);
  }));
  const bool optimal = cfg_.optimal_assignment, with_log_assign = o.log_assign || optimal;
  std::vector<int32_t> m;
  std::vector<float> sc, la;
  POMONA_TRY(matches.Download(*s, m));
  POMONA_TRY(scores.Download(*s, sc));
  if (with_log_assign) POMONA_TRY(log_assign.Download(*s, la));
  fm.CountStream(*s);
  fm.stats.host_ms += MsSince(t_record);
  const auto t_run = Clock::now();
  POMONA_TRY(s->Run());
  if (fm.stats.fruitlets_encoded > encoded) POMONA_TRY(fm.shape_encoder->CheckStatus());
  forget.ran = true;
  // The stream's wall time, split as its phases' device (native: host) times split it.
  const double run_ms = MsSince(t_run);
  double enc = 0, all = 0;
  for (const auto& p : s->phases()) {
    all += p.ms;
    if (p.label == "encoder") enc += p.ms;
  }
  const double enc_ms = all > 0 ? run_ms * enc / all : 0;
  fm.stats.encoder_ms += enc_ms;
  fm.stats.transformer_ms += run_ms - enc_ms;
  for (const auto& t : s->timings()) timings_.push_back(t);
  auto out = ReadMatches(pairs, L, m, sc, la, with_log_assign, T);
  if (optimal)
    for (auto& r : out) {
      OptimalMatches(r, T, cfg_.threshold);
      if (!o.log_assign) r.log_assign.clear();
    }
  return out;
}

}  // namespace pomona
