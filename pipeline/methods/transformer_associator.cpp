// The paper's model behind the Associator interface: the whole batch of pairs goes to the
// device in one Matcher::Run (one stream, one readback).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <unordered_map>
#include <unistd.h>

#include "pomona/matcher.h"
#include "pipeline/matcher/model_path.h"
#include "pipeline/methods/transformer_associator.h"

namespace pomona {
namespace {

// The fruitlets the model sees: those with a cloud, at most max_tokens (most points first,
// ties to the lower id), in id order, as tools/train/data.py selects them.
std::vector<const Fruitlet*> Tokens(const ClusterCloud& c, uint32_t max_tokens) {
  std::vector<const Fruitlet*> f;
  for (const auto& x : c.fruitlets)
    if (!x.points.empty()) f.push_back(&x);
  if (f.size() > max_tokens) {
    std::stable_sort(f.begin(), f.end(), [](const Fruitlet* a, const Fruitlet* b) {
      return a->points.size() != b->points.size() ? a->points.size() > b->points.size() : a->id < b->id;
    });
    f.resize(max_tokens);
    std::sort(f.begin(), f.end(), [](const Fruitlet* a, const Fruitlet* b) { return a->id < b->id; });
  }
  return f;
}

Cloud ToCloud(const Fruitlet& f) {
  Cloud c;
  c.reserve(f.points.size());
  for (const auto& p : f.points) c.push_back({p.x(), p.y(), p.z()});
  return c;
}

class TransformerAssociator : public Associator {
 public:
  explicit TransformerAssociator(std::unique_ptr<Matcher> m) : m_(std::move(m)) {}
  std::string name() const override { return "transformer"; }
  Result<std::vector<Association>> Run(const std::vector<CloudPair>& pairs) override {
    const auto t0 = std::chrono::steady_clock::now();
    const uint32_t T = m_->config().max_tokens;
    // Each capture's tokens once, however many pairs it is in; the pairs refer to them.
    struct CaptureTokens {
      std::vector<const Fruitlet*> fruitlets;
      std::vector<Cloud> clouds;
    };
    std::unordered_map<const ClusterCloud*, CaptureTokens> tokens;
    auto tokens_of = [&](const ClusterCloud* c) -> const CaptureTokens& {
      auto [it, fresh] = tokens.try_emplace(c);
      if (fresh) {
        it->second.fruitlets = Tokens(*c, T);
        for (const Fruitlet* f : it->second.fruitlets) it->second.clouds.push_back(ToCloud(*f));
      }
      return it->second;
    };
    std::vector<ClusterPairRef> in(pairs.size());
    std::vector<const std::vector<const Fruitlet*>*> ta(pairs.size()), tb(pairs.size());
    for (size_t i = 0; i < pairs.size(); ++i) {
      const CaptureTokens& a = tokens_of(pairs[i].first);
      const CaptureTokens& b = tokens_of(pairs[i].second);
      ta[i] = &a.fruitlets;
      tb[i] = &b.fruitlets;
      for (const Cloud& c : a.clouds) in[i].a.push_back(&c);
      for (const Cloud& c : b.clouds) in[i].b.push_back(&c);
    }
    prepare_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    POMONA_ASSIGN(auto res, m_->Run(in));
    std::vector<Association> out(pairs.size());
    for (size_t i = 0; i < pairs.size(); ++i) {
      for (size_t k = 0; k < ta[i]->size(); ++k) {
        const int j = res[i].m0[k];
        if (j >= 0) out[i].matches.push_back({(*ta[i])[k]->id, (*tb[i])[static_cast<size_t>(j)]->id, res[i].scores0[k]});
      }
      std::vector<int> ia, ib;
      for (const auto& f : pairs[i].first->fruitlets) ia.push_back(f.id);
      for (const auto& f : pairs[i].second->fruitlets) ib.push_back(f.id);
      CompleteUnmatched(out[i], ia, ib);
    }
    return out;
  }

  std::vector<std::pair<std::string, double>> Counters() const override {
    const MatcherStats s = m_->stats();
    return {{"pairs", double(s.pairs)},
            {"fruitlets_encoded", double(s.fruitlets_encoded)},
            {"fruitlets_reused", double(s.fruitlets_reused)},
            {"streams", double(s.streams)},
            {"submits", double(s.context_submits)},
            {"host_waits", double(s.context_waits)},
            {"dispatches", double(s.dispatches)},
            {"barriers", double(s.barriers)},
            {"commands", double(s.commands)},
            {"staged_bytes", double(s.staged_bytes)},
            {"encoder_ms", s.encoder_ms},
            {"transformer_ms", s.transformer_ms}};
  }

  std::vector<StageTime> StageTimes() const override {
    const MatcherStats s = m_->stats();
    return {{"inputs", prepare_ms_ + s.host_ms, "fruitlet clouds and box corners"},
            {"encoder", s.encoder_ms,
             std::to_string(s.fruitlets_encoded) + " fruitlets encoded, " + std::to_string(s.fruitlets_reused) + " reused"},
            {"transformer", s.transformer_ms,
             std::to_string(s.pairs) + " pairs; the matcher on the device: " + std::to_string(s.context_submits) + " submits, " +
                 std::to_string(s.context_waits) + " host waits, " + std::to_string(s.dispatches) + " dispatches, " +
                 std::to_string(s.barriers) + " barriers, " + std::to_string(s.staged_bytes >> 10) + " KiB staged"}};
  }

 private:
  std::unique_ptr<Matcher> m_;
  double prepare_ms_ = 0;
};

}  // namespace

Result<std::unique_ptr<Associator>> MakeTransformerAssociator(const std::string& model, const std::string& ablation,
                                                              std::shared_ptr<Context> ctx, bool scans) {
  POMONA_ASSIGN(std::string path, ResolveModelPath(model, ablation, scans));
  if (!ctx) {
    POMONA_ASSIGN(ctx, Context::Create());
  }
  POMONA_ASSIGN(auto m, Matcher::Load(ctx, path));
  return std::unique_ptr<Associator>(new TransformerAssociator(std::move(m)));
}

}  // namespace pomona
