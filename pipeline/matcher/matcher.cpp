#include "pipeline/matcher/matcher.h"

#include <Eigen/Dense>
#include <algorithm>
#include <unordered_map>
#include <cmath>
#include <nlohmann/json.hpp>

#include "kernels/add.h"
#include "kernels/attention.h"
#include "kernels/coord_hash.h"
#include "kernels/downsample.h"
#include "kernels/dual_softmax.h"
#include "kernels/gemm.h"
#include "kernels/kernel_map.h"
#include "kernels/layernorm.h"
#include "kernels/sparse_conv.h"
#include "kernels/voxel_pool.h"
#include "kernels/voxelize.h"

namespace pomona {

namespace {

using Buf = std::shared_ptr<Buffer>;

// FNV-1a over a cloud's bytes: finds repeated clouds in a batch (equality is still checked).
uint64_t HashCloud(const Cloud& c) {
  uint64_t h = 1469598103934665603ull;
  const auto* b = reinterpret_cast<const unsigned char*>(c.data());
  for (size_t i = 0; i < c.size() * sizeof(c[0]); ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

Result<Buf> MakeBuf(const std::shared_ptr<Context>& ctx, uint64_t bytes) {
  POMONA_ASSIGN(auto b, Buffer::Create(ctx, std::max<uint64_t>(bytes, 16)));
  return Buf(std::move(b));
}

struct Linear {
  Gemm op;
  Buf w, b;
};

struct Block {
  Buf n1g, n1b, n2g, n2b;
  Linear qkv, out, fc1, fc2;
};

}  // namespace

struct Matcher::Impl {
  std::shared_ptr<Context> ctx;
  MatcherConfig cfg;
  // encoder
  std::shared_ptr<SparseConv> stem;
  std::vector<std::shared_ptr<SparseConv>> down, conv;
  std::shared_ptr<KernelMap> map2, map3;
  std::shared_ptr<VoxelPool> pool;
  // capacity-bound ops and buffers (grow-only cache)
  uint64_t cap0 = 0;
  std::shared_ptr<Voxelize> vox;
  std::vector<std::shared_ptr<Downsample>> downs;
  Buf coords[2], table[2], nbr, fa, fb, ones, counts, status;
  // matcher
  Linear shape_proj, pos1, pos2, head;
  std::vector<Block> self_blk, cross_blk;
  std::shared_ptr<LayerNorm> ln;
  std::shared_ptr<Attention> att_self, att_cross;
  std::shared_ptr<DualSoftmax> dual;
  std::shared_ptr<Add> add;
  uint32_t chunk_pairs = 0;
  Buf x, nrm, qkv, att, y, h, f;

  Status LoadLinear(const Weights& w, const std::string& name, uint32_t out, uint32_t in, Activation act,
                    Linear& l, float scale = 1.f) {
    POMONA_ASSIGN(auto W, w.Get(name + ".weight", {out, in}));
    POMONA_ASSIGN(auto b, w.Get(name + ".bias", {out}));
    if (scale != 1.f)
      for (auto& v : W) v *= scale;
    POMONA_ASSIGN(l.op, Gemm::Create(ctx, out, in, {.act = act}));
    POMONA_ASSIGN(l.w, DeviceVector(ctx, W));
    POMONA_ASSIGN(l.b, DeviceVector(ctx, b));
    return {};
  }
  // Several torch Linear layers stacked along the output dimension into one gemm.
  Status LoadStacked(const Weights& w, const std::vector<std::pair<std::string, uint32_t>>& parts, uint32_t in,
                     Linear& l) {
    std::vector<float> W, B;
    uint32_t out = 0;
    for (const auto& [name, n] : parts) {
      POMONA_ASSIGN(auto wi, w.Get(name + ".weight", {n, in}));
      POMONA_ASSIGN(auto bi, w.Get(name + ".bias", {n}));
      W.insert(W.end(), wi.begin(), wi.end());
      B.insert(B.end(), bi.begin(), bi.end());
      out += n;
    }
    POMONA_ASSIGN(l.op, Gemm::Create(ctx, out, in, {}));
    POMONA_ASSIGN(l.w, DeviceVector(ctx, W));
    POMONA_ASSIGN(l.b, DeviceVector(ctx, B));
    return {};
  }
  Status LoadVec(const Weights& w, const std::string& name, uint32_t n, Buf& b) {
    POMONA_ASSIGN(auto v, w.Get(name, {n}));
    POMONA_ASSIGN(b, DeviceVector(ctx, v));
    return {};
  }
  Status LoadConv(const Weights& w, const std::string& name, uint32_t kv, uint32_t cin, uint32_t cout,
                  std::shared_ptr<SparseConv>& c) {
    POMONA_ASSIGN(auto W, w.Get(name + ".weight", {kv, cin, cout}));
    POMONA_ASSIGN(auto b, w.Get(name + ".bias", {cout}));
    POMONA_ASSIGN(auto op, SparseConv::Create(ctx, cin, cout, kv, true));
    POMONA_TRY(op.SetWeights(W, b));
    c = std::make_shared<SparseConv>(std::move(op));
    return {};
  }

  void Rec(Stream& s, const Linear& l, const Buffer& in, Buffer& out, uint64_t M) const {
    BufferView bv(*l.b);
    l.op.Record(s, in, *l.w, &bv, out, M);
  }

  // Encoder chunk plan: fruitlets [f0, f1) with their points and per-level capacities.
  struct Chunk {
    size_t f0, f1;
    uint64_t caps[5];
    std::vector<float> hi, lo;
    std::vector<uint32_t> rows;
  };

  uint64_t feat_cap = 0;
  // caps: the largest per-level capacity over the chunks of this run.
  Status EnsureEncoder(uint64_t cap0_needed, const uint64_t* caps) {
    uint64_t feat = 0;
    for (int i = 0; i < 5; ++i) feat = std::max<uint64_t>(feat, caps[i] * cfg.encoder_channels[i]);
    if (feat > feat_cap) {
      feat_cap = std::max<uint64_t>(feat, 4096);
      POMONA_ASSIGN(fa, MakeBuf(ctx, feat_cap * 4));
      POMONA_ASSIGN(fb, MakeBuf(ctx, feat_cap * 4));
    }
    if (cap0_needed <= cap0) return {};
    cap0 = std::max<uint64_t>(cap0_needed, 1024);
    POMONA_ASSIGN(auto v, Voxelize::Create(ctx, cap0, cfg.voxel_size));
    vox = std::make_shared<Voxelize>(std::move(v));
    downs.clear();
    for (int i = 0; i < 4; ++i) {
      POMONA_ASSIGN(auto d, Downsample::Create(ctx, cap0));
      downs.push_back(std::make_shared<Downsample>(std::move(d)));
    }
    for (int i = 0; i < 2; ++i) {
      POMONA_ASSIGN(coords[i], MakeBuf(ctx, cap0 * 16));
      POMONA_ASSIGN(table[i], MakeBuf(ctx, HashCapacity(cap0) * 4));
    }
    POMONA_ASSIGN(nbr, MakeBuf(ctx, cap0 * 27 * 4));
    POMONA_ASSIGN(ones, MakeBuf(ctx, cap0 * 4));
    POMONA_TRY(ones->Fill(FloatBits(1.f)));
    return {};
  }

  // Plans chunks of whole fruitlets (points on the host in float64, split to float pairs).
  std::vector<Chunk> Plan(const std::vector<const Cloud*>& clouds, const std::vector<uint32_t>& rows,
                          uint64_t chunk_points) const {
    std::vector<Chunk> chunks;
    Chunk cur{};
    auto flush = [&](size_t end) {
      cur.f1 = end;
      if (cur.f1 > cur.f0) chunks.push_back(std::move(cur));
      cur = Chunk{};
      cur.f0 = end;
    };
    cur.f0 = 0;
    uint64_t boxes[5] = {0, 0, 0, 0, 0};
    for (size_t f = 0; f < clouds.size(); ++f) {
      const Cloud& c = *clouds[f];
      if (!cur.hi.empty() && cur.hi.size() / 4 + c.size() > chunk_points) {
        for (int l = 0; l < 5; ++l) cur.caps[l] = boxes[l];
        flush(f);
        std::fill(boxes, boxes + 5, 0);
      }
      const uint32_t local = uint32_t(f - cur.f0);
      cur.rows.push_back(rows[f]);
      if (c.empty()) continue;
      const auto u = Matcher::ShapeNormalize(c);
      std::vector<std::array<double, 3>> xyz(u.begin(), u.end());
      std::vector<int32_t> b(u.size(), int32_t(local));
      std::vector<float> h, l;
      Voxelize::SplitPoints(xyz, b, h, l);
      cur.hi.insert(cur.hi.end(), h.begin(), h.end());
      cur.lo.insert(cur.lo.end(), l.begin(), l.end());
      // Exact per-level bounds: voxels at stride s lie in the fruitlet's box of stride-s cells.
      int64_t mn[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, mx[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
      for (const auto& p : u)
        for (int a = 0; a < 3; ++a) {
          const int64_t v = int64_t(std::floor(p[a] / cfg.voxel_size));
          mn[a] = std::min(mn[a], v);
          mx[a] = std::max(mx[a], v);
        }
      boxes[0] += u.size();
      for (int lv = 1; lv < 5; ++lv) {
        const int64_t s = int64_t{1} << lv;
        uint64_t cells = 1;
        for (int a = 0; a < 3; ++a) {
          auto fl = [&](int64_t v) { return v >= 0 ? v / s : -((-v + s - 1) / s); };
          cells *= uint64_t(fl(mx[a]) - fl(mn[a]) + 1);
        }
        boxes[lv] += std::min<uint64_t>(cells, u.size());
      }
    }
    for (int l = 0; l < 5; ++l) cur.caps[l] = boxes[l];
    flush(clouds.size());
    for (auto& ch : chunks) {
      for (int l = 1; l < 5; ++l) ch.caps[l] = std::max<uint64_t>(1, std::min(ch.caps[l], ch.caps[l - 1]));
      ch.caps[0] = std::max<uint64_t>(ch.caps[0], 1);
    }
    return chunks;
  }

  Status RecordEncoderBody(Stream& s, const Chunk& ch, Buffer& desc, const Buffer& phi, const Buffer& plo, uint32_t n,
                           uint32_t F) {
    const auto& C = cfg.encoder_channels;
    vox->Record(s, phi, &plo, n, *counts, 0, *coords[0], *table[0], *status);
    map3->Record(s, *coords[0], *counts, 0, ch.caps[0], *coords[0], 0, *table[0], 1, *nbr);
    stem->Record(s, *ones, *nbr, *counts, 0, ch.caps[0], *fa);
    for (uint32_t i = 0; i < 4; ++i) {
      const int32_t s_in = 1 << i, s_out = 2 << i;
      const uint32_t pin = i % 2, pout = 1 - pin;  // ping-pong coordinate/table buffers
      downs[i]->Record(s, *coords[pin], *counts, i, s_out, i + 1, *coords[pout], *table[pout], *status);
      map2->Record(s, *coords[pout], *counts, i + 1, ch.caps[i + 1], *coords[pin], i, *table[pin], s_in, *nbr);
      down[i]->Record(s, *fa, *nbr, *counts, i + 1, ch.caps[i + 1], *fb);
      map3->Record(s, *coords[pout], *counts, i + 1, ch.caps[i + 1], *coords[pout], i + 1, *table[pout], s_out, *nbr);
      conv[i]->Record(s, *fb, *nbr, *counts, i + 1, ch.caps[i + 1], *fa);
    }
    // After 4 levels the coordinates are back in buffer 0 (pout of level 3 = 0).
    POMONA_ASSIGN(auto rows, DeviceVector(ctx, ch.rows));
    keep.push_back(std::move(rows));
    pool->Record(s, *fa, *coords[0], *counts, 4, F, *keep.back(), desc);
    (void)C;
    return {};
  }

  std::vector<Buf> keep;  // buffers that must outlive the current stream

  // Records the encoder for `clouds` into stream s: descriptor of clouds[i] to row rows[i] of
  // desc. Each chunk's points get their own buffers (kept in `keep`) so that one submission
  // holds every chunk.
  Status RecordEncoder(Stream& s, const std::vector<const Cloud*>& clouds, const std::vector<uint32_t>& rows,
                       Buffer& desc, uint64_t chunk_points) {
    auto chunks = Plan(clouds, rows, chunk_points);
    uint64_t caps[5] = {1, 1, 1, 1, 1};
    for (auto& ch : chunks)
      for (int l = 0; l < 5; ++l) caps[l] = std::max(caps[l], ch.caps[l]);
    POMONA_TRY(EnsureEncoder(caps[0], caps));
    for (const auto& ch : chunks) {
      POMONA_ASSIGN(Buf ph, DeviceVector(ctx, ch.hi));
      POMONA_ASSIGN(Buf pl, DeviceVector(ctx, ch.lo));
      keep.push_back(ph);
      keep.push_back(pl);
      s.Fill(*counts, 0);
      POMONA_TRY(RecordEncoderBody(s, ch, desc, *ph, *pl, uint32_t(ch.hi.size() / 4), uint32_t(ch.f1 - ch.f0)));
    }
    return {};
  }

  Status EnsureMatcher(uint32_t cp) {
    if (cp <= chunk_pairs) return {};
    chunk_pairs = cp;
    const uint64_t M = uint64_t{cp} * 2 * cfg.max_tokens, d = cfg.d_model;
    POMONA_ASSIGN(x, MakeBuf(ctx, M * d * 4));
    POMONA_ASSIGN(nrm, MakeBuf(ctx, M * d * 4));
    POMONA_ASSIGN(qkv, MakeBuf(ctx, M * 3 * d * 4));
    POMONA_ASSIGN(att, MakeBuf(ctx, M * d * 4));
    POMONA_ASSIGN(y, MakeBuf(ctx, M * d * 4));
    POMONA_ASSIGN(h, MakeBuf(ctx, M * cfg.ffn_mult * d * 4));
    POMONA_ASSIGN(f, MakeBuf(ctx, M * (d + 1) * 4));
    return {};
  }

  void RecordBlock(Stream& s, const Block& b, const Attention& a, uint64_t M, uint32_t np, BufferView cnt) {
    const uint64_t d = cfg.d_model;
    ln->Record(s, *x, *b.n1g, *b.n1b, *nrm, M);
    Rec(s, b.qkv, *nrm, *qkv, M);
    a.Record(s, *qkv, cnt, *att, np);
    Rec(s, b.out, *att, *y, M);
    add->Record(s, *x, *y, *x, M * d);
    ln->Record(s, *x, *b.n2g, *b.n2b, *nrm, M);
    Rec(s, b.fc1, *nrm, *h, M);
    Rec(s, b.fc2, *h, *y, M);
    add->Record(s, *x, *y, *x, M * d);
  }
};

Matcher::~Matcher() = default;

Result<MatcherConfig> ConfigFromModelCard(const std::string& text) {
  MatcherConfig c;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    return Fail(std::string("model card is not JSON: ") + e.what());
  }
  if (j.contains("threshold") && j["threshold"].is_number()) c.threshold = j["threshold"].get<float>();
  if (!j.contains("config")) return c;
  const auto& k = j["config"];
  auto u = [&](const char* name, uint32_t& v) {
    if (k.contains(name)) v = k[name].get<uint32_t>();
  };
  u("d_model", c.d_model);
  u("n_heads", c.n_heads);
  u("n_layers", c.n_layers);
  u("ffn_mult", c.ffn_mult);
  u("max_tokens", c.max_tokens);
  u("shape_dim", c.shape_dim);
  if (k.contains("encoder_channels")) c.encoder_channels = k["encoder_channels"].get<std::vector<uint32_t>>();
  if (k.contains("voxel_size")) c.voxel_size = k["voxel_size"].get<double>();
  if (k.contains("pos_scale")) c.pos_scale = k["pos_scale"].get<float>();
  if (k.contains("layernorm_eps")) c.layernorm_eps = k["layernorm_eps"].get<float>();
  if (k.contains("use_shape")) c.use_shape = k["use_shape"].get<bool>();
  if (k.contains("use_pos")) c.use_pos = k["use_pos"].get<bool>();
  if (k.contains("pos_mode")) {
    const std::string m = k["pos_mode"].get<std::string>();
    if (m != "median_z" && m != "box") return Fail("model card: pos_mode " + m + " is not median_z or box");
    c.pos_box = m == "box";
  }
  return c;
}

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
  if (cfg.encoder_channels.size() != 5) return Fail("config: encoder_channels must have 5 entries");
  if (cfg.encoder_channels[4] != cfg.shape_dim) return Fail("config: last encoder channel != shape_dim");
  std::unique_ptr<Matcher> m(new Matcher());
  m->cfg_ = cfg;
  m->impl_ = std::make_unique<Impl>();
  Impl& I = *m->impl_;
  I.ctx = ctx;
  I.cfg = cfg;
  const uint32_t d = cfg.d_model, T = cfg.max_tokens;
  const auto& C = cfg.encoder_channels;
  if (cfg.use_shape) {
    POMONA_TRY(I.LoadConv(w, "shape_encoder.stem", 27, 1, C[0], I.stem));
    I.down.resize(4);
    I.conv.resize(4);
    for (int i = 0; i < 4; ++i) {
      const std::string b = "shape_encoder.blocks." + std::to_string(i);
      POMONA_TRY(I.LoadConv(w, b + ".down", 8, C[i], C[i + 1], I.down[i]));
      POMONA_TRY(I.LoadConv(w, b + ".conv", 27, C[i + 1], C[i + 1], I.conv[i]));
    }
    POMONA_TRY(I.LoadLinear(w, "shape_proj", d, cfg.shape_dim, Activation::kNone, I.shape_proj));
    POMONA_ASSIGN(auto m2, KernelMap::Create(ctx, 2));
    POMONA_ASSIGN(auto m3, KernelMap::Create(ctx, 3));
    I.map2 = std::make_shared<KernelMap>(std::move(m2));
    I.map3 = std::make_shared<KernelMap>(std::move(m3));
    POMONA_ASSIGN(auto pool, VoxelPool::Create(ctx, cfg.shape_dim));
    I.pool = std::make_shared<VoxelPool>(std::move(pool));
  }
  if (cfg.use_pos) {
    POMONA_TRY(I.LoadLinear(w, "positional_encoder.fc1", d, cfg.corner_values(), Activation::kRelu, I.pos1, cfg.pos_scale));
    POMONA_TRY(I.LoadLinear(w, "positional_encoder.fc2", d, d, Activation::kNone, I.pos2));
  }
  for (uint32_t l = 0; l < cfg.n_layers; ++l)
    for (int which = 0; which < 2; ++which) {
      const std::string b = "layers." + std::to_string(l) + (which ? ".cross_block" : ".self_block");
      Block blk;
      POMONA_TRY(I.LoadVec(w, b + ".norm1.weight", d, blk.n1g));
      POMONA_TRY(I.LoadVec(w, b + ".norm1.bias", d, blk.n1b));
      POMONA_TRY(I.LoadVec(w, b + ".norm2.weight", d, blk.n2g));
      POMONA_TRY(I.LoadVec(w, b + ".norm2.bias", d, blk.n2b));
      POMONA_TRY(I.LoadStacked(w, {{b + ".attn.q", d}, {b + ".attn.k", d}, {b + ".attn.v", d}}, d, blk.qkv));
      POMONA_TRY(I.LoadLinear(w, b + ".attn.out", d, d, Activation::kNone, blk.out));
      POMONA_TRY(I.LoadLinear(w, b + ".ffn.fc1", cfg.ffn_mult * d, d, Activation::kGelu, blk.fc1));
      POMONA_TRY(I.LoadLinear(w, b + ".ffn.fc2", d, cfg.ffn_mult * d, Activation::kNone, blk.fc2));
      (which ? I.cross_blk : I.self_blk).push_back(std::move(blk));
    }
  const std::string head = "match_assignment." + std::to_string(cfg.n_layers - 1);
  POMONA_TRY(I.LoadStacked(w, {{head + ".final_proj", d}, {head + ".matchability", 1}}, d, I.head));
  POMONA_ASSIGN(auto ln, LayerNorm::Create(ctx, d, cfg.layernorm_eps));
  I.ln = std::make_shared<LayerNorm>(std::move(ln));
  POMONA_ASSIGN(auto as, Attention::Create(ctx, d, cfg.n_heads, T, false));
  POMONA_ASSIGN(auto ac, Attention::Create(ctx, d, cfg.n_heads, T, true));
  I.att_self = std::make_shared<Attention>(std::move(as));
  I.att_cross = std::make_shared<Attention>(std::move(ac));
  POMONA_ASSIGN(auto ds, DualSoftmax::Create(ctx, d, T));
  I.dual = std::make_shared<DualSoftmax>(std::move(ds));
  POMONA_ASSIGN(auto add, Add::Create(ctx));
  I.add = std::make_shared<Add>(std::move(add));
  POMONA_ASSIGN(I.counts, MakeBuf(ctx, 64));
  POMONA_ASSIGN(auto st, CoordHash::CreateStatus(ctx));
  I.status = std::move(st);
  return m;
}

Result<std::vector<float>> Matcher::ShapeDescriptors(const std::vector<Cloud>& clouds, const MatcherRunOptions& o) {
  Impl& I = *impl_;
  if (!cfg_.use_shape) return Fail("this model has no shape encoder (use_shape = false)");
  std::vector<const Cloud*> cp;
  std::vector<uint32_t> rows;
  for (size_t i = 0; i < clouds.size(); ++i) {
    cp.push_back(&clouds[i]);
    rows.push_back(uint32_t(i));
  }
  POMONA_ASSIGN(auto desc, MakeBuf(I.ctx, clouds.size() * cfg_.shape_dim * 4));
  POMONA_ASSIGN(auto s, Stream::Create(I.ctx, {.timestamps = o.timestamps}));
  I.keep.clear();
  POMONA_TRY(I.status->Fill(0));
  POMONA_TRY(I.RecordEncoder(*s, cp, rows, *desc, o.chunk_points));
  POMONA_TRY(s->Run());
  timings_ = s->timings();
  I.keep.clear();
  POMONA_TRY(CoordHash::CheckStatus(*I.status));
  return desc->Read<float>(clouds.size() * cfg_.shape_dim);
}

Result<std::vector<PairMatches>> Matcher::Run(const std::vector<ClusterPair>& pairs, const MatcherRunOptions& o) {
  Impl& I = *impl_;
  const uint32_t T = cfg_.max_tokens, d = cfg_.d_model, P = uint32_t(pairs.size());
  if (!P) return std::vector<PairMatches>{};
  const uint64_t rows_total = uint64_t{P} * 2 * T;
  std::vector<uint32_t> counts(P * 2);
  std::vector<const Cloud*> clouds;
  std::vector<uint32_t> rows;
  const uint32_t nc = cfg_.corner_values();
  std::vector<float> corners(rows_total * nc, 0.f);
  for (uint32_t p = 0; p < P; ++p)
    for (int g = 0; g < 2; ++g) {
      const auto& side = g ? pairs[p].b : pairs[p].a;
      if (side.size() > T) return Fail("pair " + std::to_string(p) + " has more than " + std::to_string(T) + " fruitlets");
      counts[p * 2 + g] = uint32_t(side.size());
      for (uint32_t t = 0; t < side.size(); ++t) {
        if (side[t].empty()) return Fail("pair " + std::to_string(p) + ": fruitlet without points");
        const uint32_t row = (p * 2 + g) * T + t;
        clouds.push_back(&side[t]);
        rows.push_back(row);
        if (cfg_.use_pos) {
          const auto c = PositionCorners(side[t], cfg_.pos_box);
          for (uint32_t k = 0; k < nc; ++k) corners[uint64_t(row) * nc + k] = float(c[k]);
        }
      }
    }
  POMONA_ASSIGN(auto s, Stream::Create(I.ctx, {.timestamps = o.timestamps, .max_timestamps = 16384}));
  I.keep.clear();
  POMONA_TRY(I.status->Fill(0));
  POMONA_ASSIGN(auto desc, MakeBuf(I.ctx, rows_total * cfg_.shape_dim * 4));
  Buf udesc;
  if (cfg_.use_shape) {
    // A capture's fruitlets recur in every pair of that capture: each distinct cloud is
    // encoded once, and one multi-region copy puts its descriptor on every row that holds it.
    const uint64_t row_bytes = uint64_t{cfg_.shape_dim} * 4;
    std::vector<const Cloud*> unique;
    std::vector<uint32_t> unique_rows;
    std::vector<Stream::CopyRegion> gather;
    std::unordered_map<uint64_t, std::vector<uint32_t>> by_hash;
    for (size_t i = 0; i < clouds.size(); ++i) {
      auto& same = by_hash[HashCloud(*clouds[i])];
      uint32_t u = UINT32_MAX;
      for (uint32_t c : same)
        if (*unique[c] == *clouds[i]) u = c;
      if (u == UINT32_MAX) {
        u = uint32_t(unique.size());
        same.push_back(u);
        unique.push_back(clouds[i]);
        unique_rows.push_back(u);
      }
      gather.push_back({u * row_bytes, uint64_t{rows[i]} * row_bytes, row_bytes});
    }
    POMONA_ASSIGN(udesc, MakeBuf(I.ctx, unique.size() * row_bytes));
    s->Fill(*desc, 0);
    POMONA_TRY(I.RecordEncoder(*s, unique, unique_rows, *udesc, o.chunk_points));
    s->Copy(*udesc, *desc, gather);
  }
  POMONA_ASSIGN(auto dcorners, DeviceVector(I.ctx, corners));
  POMONA_ASSIGN(auto dcounts, DeviceVector(I.ctx, counts));
  const uint64_t T1 = T + 1;
  POMONA_ASSIGN(auto dP, MakeBuf(I.ctx, uint64_t{P} * T1 * T1 * 4));
  POMONA_ASSIGN(auto dm, MakeBuf(I.ctx, uint64_t{P} * 2 * T * 4));
  POMONA_ASSIGN(auto dsc, MakeBuf(I.ctx, uint64_t{P} * T * 4));
  // Transformer in chunks of pairs (a multiple of 8 keeps every view offset aligned).
  const uint32_t cp = std::max<uint32_t>(8, (std::min(o.chunk_pairs, P) + 7) / 8 * 8);
  POMONA_TRY(I.EnsureMatcher(cp));
  for (uint32_t p0 = 0; p0 < P; p0 += cp) {
    const uint32_t np = std::min(cp, P - p0);
    const uint64_t M = uint64_t{np} * 2 * T, r0 = uint64_t{p0} * 2 * T;
    const BufferView cnt(*dcounts, uint64_t{p0} * 2 * 4, uint64_t{np} * 2 * 4);
    if (cfg_.use_shape) {
      BufferView b(*I.shape_proj.b);
      I.shape_proj.op.Record(*s, BufferView(*desc, r0 * cfg_.shape_dim * 4, M * cfg_.shape_dim * 4), *I.shape_proj.w,
                             &b, *I.x, M);
    }
    if (cfg_.use_pos) {
      BufferView b1(*I.pos1.b), b2(*I.pos2.b);
      I.pos1.op.Record(*s, BufferView(*dcorners, r0 * nc * 4, M * nc * 4), *I.pos1.w, &b1, *I.h, M);
      I.pos2.op.Record(*s, *I.h, *I.pos2.w, &b2, cfg_.use_shape ? *I.y : *I.x, M);
      if (cfg_.use_shape) I.add->Record(*s, *I.x, *I.y, *I.x, M * d);
    }
    for (uint32_t l = 0; l < cfg_.n_layers; ++l) {
      I.RecordBlock(*s, I.self_blk[l], *I.att_self, M, np, cnt);
      I.RecordBlock(*s, I.cross_blk[l], *I.att_cross, M, np, cnt);
    }
    I.Rec(*s, I.head, *I.x, *I.f, M);
    I.dual->Record(*s, *I.f, cnt, BufferView(*dP, uint64_t{p0} * T1 * T1 * 4, uint64_t{np} * T1 * T1 * 4),
                   BufferView(*dm, uint64_t{p0} * 2 * T * 4, uint64_t{np} * 2 * T * 4),
                   BufferView(*dsc, uint64_t{p0} * T * 4, uint64_t{np} * T * 4), np, cfg_.threshold);
  }
  POMONA_TRY(s->Run());
  timings_ = s->timings();
  I.keep.clear();
  POMONA_TRY(CoordHash::CheckStatus(*I.status));
  // The one readback: matches and scores (and the log assignments when asked for).
  POMONA_ASSIGN(auto m, dm->Read<int32_t>(uint64_t{P} * 2 * T));
  POMONA_ASSIGN(auto sc, dsc->Read<float>(uint64_t{P} * T));
  std::vector<float> la;
  if (o.log_assign) {
    POMONA_ASSIGN(la, dP->Read<float>(uint64_t{P} * T1 * T1));
  }
  std::vector<PairMatches> out(P);
  for (uint32_t p = 0; p < P; ++p) {
    out[p].m0.assign(m.begin() + uint64_t(p * 2) * T, m.begin() + uint64_t(p * 2) * T + counts[p * 2]);
    out[p].m1.assign(m.begin() + uint64_t(p * 2 + 1) * T, m.begin() + uint64_t(p * 2 + 1) * T + counts[p * 2 + 1]);
    out[p].scores0.assign(sc.begin() + uint64_t(p) * T, sc.begin() + uint64_t(p) * T + counts[p * 2]);
    if (o.log_assign) out[p].log_assign.assign(la.begin() + uint64_t(p) * T1 * T1, la.begin() + uint64_t(p + 1) * T1 * T1);
  }
  return out;
}

}  // namespace pomona
