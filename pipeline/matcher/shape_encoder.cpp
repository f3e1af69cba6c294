#include "pipeline/matcher/shape_encoder.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "pipeline/matcher/pca_geometry.h"
#include "runtime/thread_pool.h"

namespace pomona {

namespace {

Result<SparseConv> LoadConv(const std::shared_ptr<Context>& ctx, const Weights& w, const std::string& name,
                            uint32_t kv, uint32_t cin, uint32_t cout) {
  POMONA_ASSIGN(auto W, w.Get(name + ".weight", {kv, cin, cout}));
  POMONA_ASSIGN(auto b, w.Get(name + ".bias", {cout}));
  POMONA_ASSIGN(auto op, SparseConv::Create(ctx, cin, cout, kv, true));
  POMONA_TRY(op.SetWeights(W, b));
  return op;
}

}  // namespace

Result<ShapeEncoder> ShapeEncoder::Load(std::shared_ptr<Context> ctx, const Weights& w, const MatcherConfig& cfg) {
  const auto& C = cfg.encoder_channels;
  // Level strides are int32 powers of two; the counts buffer has a slot per level.
  if (C.size() < 2 || C.size() > 30) return Fail("config: encoder_channels must have 2 to 30 entries");
  ShapeEncoder e;
  e.ctx_ = ctx;
  e.channels_ = C;
  e.voxel_size_ = cfg.voxel_size;
  POMONA_ASSIGN(e.stem_, LoadConv(ctx, w, "shape_encoder.stem", 27, 1, C[0]));
  for (size_t i = 0; i + 1 < C.size(); ++i) {
    const std::string b = "shape_encoder.blocks." + std::to_string(i);
    POMONA_ASSIGN(auto down, LoadConv(ctx, w, b + ".down", 8, C[i], C[i + 1]));
    POMONA_ASSIGN(auto conv, LoadConv(ctx, w, b + ".conv", 27, C[i + 1], C[i + 1]));
    e.down_.push_back(std::move(down));
    e.conv_.push_back(std::move(conv));
  }
  POMONA_ASSIGN(e.map2_, KernelMap::Create(ctx, 2));
  POMONA_ASSIGN(e.map3_, KernelMap::Create(ctx, 3));
  POMONA_ASSIGN(e.pool_, VoxelPool::Create(ctx, C.back()));
  const size_t spaces = ctx->native() ? ctx->pool().size() : 1;
  for (size_t i = 0; i < spaces; ++i) {
    POMONA_ASSIGN(auto ws, e.NewWorkspace());
    e.spaces_.push_back(std::move(ws));
  }
  return e;
}

Result<ShapeEncoder::Workspace> ShapeEncoder::NewWorkspace() const {
  Workspace ws;
  POMONA_ASSIGN(ws.counts, Tensor::Create(ctx_, DType::kU32, {std::max<uint64_t>(channels_.size(), 16)}));
  POMONA_ASSIGN(auto st, CoordHash::CreateStatus(ctx_));
  ws.status = std::move(st);
  return ws;
}

std::vector<EncoderChunk> ShapeEncoder::Plan(const std::vector<const Cloud*>& clouds,
                                             const std::vector<uint32_t>& rows, uint64_t chunk_points) const {
  const uint32_t L = levels();
  std::vector<EncoderChunk> chunks;
  EncoderChunk cur;
  std::vector<uint64_t> boxes(L, 0);
  auto flush = [&](size_t end) {
    cur.f1 = end;
    cur.caps = boxes;
    if (cur.f1 > cur.f0) chunks.push_back(std::move(cur));
    cur = EncoderChunk{};
    cur.f0 = end;
    std::fill(boxes.begin(), boxes.end(), 0);
  };
  // Each cloud's normalised points, split for the device and boxed per level, on every core
  // (the PCA frames are most of a batch's host time before the encoder); then the chunks in order.
  struct Prepared {
    std::vector<float> hi, lo;
    std::vector<uint64_t> boxes;
  };
  std::vector<Prepared> prep(clouds.size());
  auto prepare = [&](size_t f) {
    const Cloud& c = *clouds[f];
    if (c.empty()) return;
    const auto u = ShapeNormalize(c);
    std::vector<std::array<double, 3>> xyz(u.begin(), u.end());
    std::vector<int32_t> b(u.size(), 0);  // the chunk-local index is set when the chunk is known
    Voxelize::SplitPoints(xyz, b, prep[f].hi, prep[f].lo);
    // Exact per-level bounds: voxels at stride s lie in the fruitlet's box of stride-s cells.
    int64_t mn[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, mx[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
    for (const auto& p : u)
      for (int a = 0; a < 3; ++a) {
        const int64_t v = int64_t(std::floor(p[a] / voxel_size_));
        mn[a] = std::min(mn[a], v);
        mx[a] = std::max(mx[a], v);
      }
    prep[f].boxes.assign(L, 0);
    prep[f].boxes[0] = u.size();
    for (uint32_t lv = 1; lv < L; ++lv) {
      const int64_t s = int64_t{1} << lv;
      uint64_t cells = 1;
      for (int a = 0; a < 3; ++a) {
        auto fl = [&](int64_t v) { return v >= 0 ? v / s : -((-v + s - 1) / s); };
        cells *= uint64_t(fl(mx[a]) - fl(mn[a]) + 1);
      }
      prep[f].boxes[lv] = std::min<uint64_t>(cells, u.size());
    }
  };
  if (ctx_->native())  // the backend's own threads, as many as it was given
    ctx_->pool().ParallelFor(clouds.size(), 8, [&](uint64_t f0, uint64_t f1) {
      for (uint64_t f = f0; f < f1; ++f) prepare(f);
    });
  else if (clouds.size() >= 16)
    ForEachOnCores(clouds.size(), prepare);
  else
    for (size_t f = 0; f < clouds.size(); ++f) prepare(f);
  for (size_t f = 0; f < clouds.size(); ++f) {
    const Cloud& c = *clouds[f];
    if (!cur.hi.empty() && cur.hi.size() / 4 + c.size() > chunk_points) flush(f);
    const uint32_t local = uint32_t(f - cur.f0);
    cur.rows.push_back(rows[f]);
    if (c.empty()) continue;
    Prepared& pf = prep[f];
    // SplitPoints' fourth value of each point is its batch element: this chunk's index.
    for (size_t i = 3; i < pf.hi.size(); i += 4) pf.hi[i] = float(local);
    cur.hi.insert(cur.hi.end(), pf.hi.begin(), pf.hi.end());
    cur.lo.insert(cur.lo.end(), pf.lo.begin(), pf.lo.end());
    for (uint32_t lv = 0; lv < L; ++lv) boxes[lv] += pf.boxes[lv];
  }
  flush(clouds.size());
  for (auto& ch : chunks) {
    for (uint32_t l = 1; l < L; ++l) ch.caps[l] = std::max<uint64_t>(1, std::min(ch.caps[l], ch.caps[l - 1]));
    ch.caps[0] = std::max<uint64_t>(ch.caps[0], 1);
  }
  return chunks;
}

Status ShapeEncoder::Reserve(Workspace& ws, const std::vector<uint64_t>& caps) const {
  uint64_t feat = 0;
  for (size_t i = 0; i < caps.size(); ++i) feat = std::max<uint64_t>(feat, caps[i] * channels_[i]);
  if (feat > ws.feature_cap) {
    ws.feature_cap = std::max<uint64_t>(feat, 4096);
    for (auto& f : ws.features) {
      POMONA_ASSIGN(f, Tensor::Create(ctx_, DType::kF32, {ws.feature_cap}));
    }
  }
  if (caps[0] <= ws.points_cap) return {};
  const uint64_t n = ws.points_cap = std::max<uint64_t>(caps[0], 1024);
  POMONA_ASSIGN(ws.voxelize, Voxelize::Create(ctx_, n, voxel_size_));
  ws.downsample.clear();
  for (size_t i = 0; i + 1 < caps.size(); ++i) {
    POMONA_ASSIGN(auto d, Downsample::Create(ctx_, n));
    ws.downsample.push_back(std::move(d));
  }
  for (int i = 0; i < 2; ++i) {
    POMONA_ASSIGN(ws.coords[i], Tensor::Create(ctx_, DType::kI32, {n, 4}));
    POMONA_ASSIGN(ws.tables[i], Tensor::Create(ctx_, DType::kU32, {HashCapacity(n)}));
  }
  POMONA_ASSIGN(ws.nbr, Tensor::Create(ctx_, DType::kU32, {n, 27}));
  POMONA_ASSIGN(ws.ones, Tensor::Create(ctx_, DType::kF32, {n}));
  POMONA_TRY(ws.ones.buffer().Fill(FloatBits(1.f)));
  return {};
}

Status ShapeEncoder::RecordChunk(Stream& s, Workspace& ws, const EncoderChunk& ch, Buffer& desc,
                                 std::vector<Tensor>& keep) const {
  const uint64_t points = ch.hi.size() / 4;
  POMONA_ASSIGN(auto hi, Tensor::Create(ctx_, DType::kF32, {points, 4}));
  POMONA_ASSIGN(auto lo, Tensor::Create(ctx_, DType::kF32, {points, 4}));
  POMONA_ASSIGN(auto rows, Tensor::Create(ctx_, DType::kU32, {ch.rows.size()}));
  POMONA_TRY(hi.Upload(s, ch.hi));
  POMONA_TRY(lo.Upload(s, ch.lo));
  POMONA_TRY(rows.Upload(s, ch.rows));
  keep.insert(keep.end(), {hi, lo, rows});
  Buffer &nbr = ws.nbr.buffer(), &fa = ws.features[0].buffer(), &fb = ws.features[1].buffer();
  // Level l: coordinates and table ping-pong between two buffers, its count in slot l, stride 2^l.
  auto level = [&](uint32_t l) {
    return SparseLevel{&ws.coords[l % 2].buffer(), &ws.tables[l % 2].buffer(), &ws.counts.buffer(), l, ch.caps[l], 1 << l};
  };
  const auto n = uint32_t(ch.hi.size() / 4), F = uint32_t(ch.f1 - ch.f0);
  s.Fill(ws.counts.buffer(), 0);
  POMONA_TRY(ws.voxelize.Record(s, hi.buffer(), &lo.buffer(), n, level(0), *ws.status));
  POMONA_TRY(map3_.Record(s, level(0), level(0), nbr));
  POMONA_TRY(stem_.Record(s, ws.ones.buffer(), nbr, level(0), fa));
  for (uint32_t i = 0; i + 1 < levels(); ++i) {
    const SparseLevel in = level(i), out = level(i + 1);
    POMONA_TRY(ws.downsample[i].Record(s, in, out, *ws.status));
    POMONA_TRY(map2_.Record(s, out, in, nbr));  // K=2 stride-2 convolution: offsets at the input's stride
    POMONA_TRY(down_[i].Record(s, fa, nbr, out, fb));
    POMONA_TRY(map3_.Record(s, out, out, nbr));
    POMONA_TRY(conv_[i].Record(s, fb, nbr, out, fa));
  }
  POMONA_TRY(pool_.Record(s, fa, level(levels() - 1), F, rows.buffer(), desc));
  return {};
}

uint64_t ShapeEncoder::ChunkPoints(uint64_t asked) const {
  if (asked) return asked;
  return ctx_->native() ? uint64_t{1} << 12 : uint64_t{1} << 18;
}

Status ShapeEncoder::Record(Stream& s, const std::vector<const Cloud*>& clouds, const std::vector<uint32_t>& rows,
                            Buffer& desc, uint64_t chunk_points, std::vector<Tensor>& keep) {
  parallel_failure_.clear();
  auto chunks = Plan(clouds, rows, ChunkPoints(chunk_points));
  std::vector<uint64_t> caps(levels(), 1);
  for (const auto& ch : chunks)
    for (size_t l = 0; l < caps.size(); ++l) caps[l] = std::max(caps[l], ch.caps[l]);
  if (ctx_->native() && spaces_.size() > 1 && chunks.size() > 1) return RecordParallel(s, std::move(chunks), caps, desc);
  Workspace& ws = spaces_[0];
  s.Fill(*ws.status, 0);
  POMONA_TRY(Reserve(ws, caps));
  // Each chunk has its own inputs, uploaded in the stream, so that one submission holds every
  // chunk and its transfers.
  for (const auto& ch : chunks) POMONA_TRY(RecordChunk(s, ws, ch, desc, keep));
  status_words_.fill(0);
  s.Download(*ws.status, 0, sizeof(status_words_), status_words_.data());
  return {};
}

// The chunks are taken in turn by one worker loop a pool thread, each with its workspace and
// stream; a chunk's ops run inline on its thread (a ParallelFor inside a pool task does). The
// workspaces' status words are OR-ed together at the end. With timings on, each op's time is
// summed over the threads (CPU time, not wall time).
Status ShapeEncoder::RecordParallel(Stream& s, std::vector<EncoderChunk> chunks, const std::vector<uint64_t>& caps,
                                    Buffer& desc) {
  const bool timed = s.timed();
  for (auto& ws : spaces_) {
    POMONA_TRY(Reserve(ws, caps));
    if (!ws.stream || ws.stream->timed() != timed) {
      POMONA_ASSIGN(ws.stream, Stream::Create(ctx_, {.timestamps = timed, .max_timestamps = 1u << 20}));
    }
  }
  status_words_.fill(0);
  auto shared = std::make_shared<std::vector<EncoderChunk>>(std::move(chunks));
  s.Host([this, shared, &desc, &s] {
    const std::vector<EncoderChunk>& all = *shared;
    std::atomic<size_t> next{0};
    std::vector<Status> failed(spaces_.size());
    std::vector<std::vector<KernelTiming>> timings(spaces_.size());
    ctx_->pool().ParallelFor(spaces_.size(), 1, [&](uint64_t w0, uint64_t w1) {
      for (uint64_t w = w0; w < w1; ++w) {
        Workspace& ws = spaces_[w];
        std::fill_n(HostPtr<uint32_t>(*ws.status), status_words_.size(), 0u);
        Status st = {};
        for (size_t c; st.ok() && (c = next++) < all.size();) st = RunChunk(ws, all[c], desc, timings[w]);
        failed[w] = st;
      }
    });
    for (size_t w = 0; w < spaces_.size(); ++w) {
      const uint32_t* words = HostPtr<const uint32_t>(*spaces_[w].status);
      for (size_t i = 0; i < status_words_.size(); ++i) status_words_[i] |= words[i];
      if (!failed[w].ok() && parallel_failure_.empty()) parallel_failure_ = failed[w].error();
      s.AddTimings(timings[w]);
    }
  }, "encoder");
  return {};
}

// One chunk on `ws`: its inputs staged, its ops recorded into the workspace's stream and run.
Status ShapeEncoder::RunChunk(Workspace& ws, const EncoderChunk& ch, Buffer& desc,
                              std::vector<KernelTiming>& timings) const {
  Stream& s = *ws.stream;
  POMONA_TRY(s.Reset());
  std::vector<Tensor> keep;
  POMONA_TRY(RecordChunk(s, ws, ch, desc, keep));
  POMONA_TRY(s.Run());
  const auto times = s.timings();
  timings.insert(timings.end(), times.begin(), times.end());
  return {};
}

Status ShapeEncoder::CheckStatus() const {
  if (!parallel_failure_.empty()) return Fail(parallel_failure_);
  return CoordHash::CheckStatusWords(status_words_.data());
}

}  // namespace pomona
