// A program built against the installed package through its public headers only
// (<pomona/pomona.h>, the only ones installed): lists the devices and opens one, and with a model
// path (the installed share/pomona/models/pomona_assoc.safetensors) loads that model, which needs
// the installed shared shape encoder file beside it, and matches a made-up cluster with itself.
// Then tracks two captures of the cluster with the installed Tracker (that model, else
// Desc-Assoc) in a season store, reopens the store and checks that the second capture's
// fruitlets kept the first one's ids; a bad model path fails with a typed error code.
#include <unistd.h>

#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <pomona/pomona.h>

namespace {

// Five round fruitlets in a row; `shift` moves the whole cluster a little (a new camera pose).
pomona::ClusterCloud MadeUpCapture(unsigned seed, float shift) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0, 1);
  pomona::ClusterCloud c;
  for (int k = 0; k < 5; ++k) {
    pomona::Fruitlet f;
    f.id = k + 1;
    for (int i = 0; i < 300; ++i) {
      Eigen::Vector3f d(g(rng), g(rng), g(rng));
      f.points.push_back(Eigen::Vector3f(0.012f * (k - 2) + shift, 0.004f * (k % 2), 0) + 0.004f * d.normalized());
    }
    c.fruitlets.push_back(f);
  }
  c.offset = Eigen::Vector3f(0, 0, 0.3f);
  c.tag_id = 5;
  return c;
}

int TrackTwoCaptures(const char* model) {
  const std::string store = "/tmp/pomona_consumer_" + std::to_string(getpid()) + ".db";
  pomona::TrackerOptions o;
  if (model) o.method.model = model; else o.method.method = "desc";
  std::vector<int64_t> first;
  for (int day = 0; day < 2; ++day) {
    auto t = pomona::Tracker::Open(store, o);  // reopened each day: the store carries the season
    if (!t.ok()) return std::fprintf(stderr, "%s\n", t.error().c_str()), 1;
    const pomona::CaptureInfo info{"cap" + std::to_string(day), "c1", day ? "2026-05-12" : "2026-05-10", 5};
    auto r = (*t)->AddClouds(info, MadeUpCapture(7 + day, 0.001f * day));
    if (!r.ok()) return std::fprintf(stderr, "%s\n", r.error().c_str()), 1;
    std::printf("%s\n", pomona::TrackResultJson(*r).c_str());
    for (size_t i = 0; i < r->fruitlets.size(); ++i) {
      if (day == 0) first.push_back(r->fruitlets[i].fruitlet);
      else if (r->fruitlets[i].fruitlet != first[i]) return std::fprintf(stderr, "fruitlet %zu changed id\n", i), 1;
    }
  }
  for (const char* ext : {"", "-wal", "-shm"}) std::remove((store + ext).c_str());
  return 0;
}

}  // namespace

// The matcher alone, on clouds in memory: the cluster matched with itself pairs every fruitlet
// with itself.
int MatchWithItself(pomona::Matcher& m) {
  pomona::ClusterPair pair;
  for (const auto& f : MadeUpCapture(3, 0).fruitlets) {
    pomona::Cloud c;
    for (const auto& p : f.points) c.push_back({p.x(), p.y(), p.z()});
    pair.a.push_back(c);
  }
  pair.b = pair.a;
  auto r = m.Run({pair});
  if (!r.ok()) return std::fprintf(stderr, "%s\n", r.error().c_str()), 1;
  for (size_t i = 0; i < pair.a.size(); ++i)
    if ((*r)[0].m0[i] != int(i)) return std::fprintf(stderr, "fruitlet %zu matched %d\n", i, (*r)[0].m0[i]), 1;
  std::printf("matched %zu fruitlets with themselves\n", pair.a.size());
  return 0;
}

int main(int argc, char** argv) {
  auto devices = pomona::ListDevices();
  if (!devices.ok() || devices->devices.empty()) return std::fprintf(stderr, "no devices listed\n"), 2;
  auto ctx = pomona::OpenContext();
  if (!ctx.ok()) {
    std::fprintf(stderr, "%s\n", ctx.error().c_str());
    return 2;
  }
  std::printf("device: %s (%s; %zu listed)\n", pomona::CapabilitiesOf(**ctx).name.c_str(),
              pomona::ToString(pomona::CapabilitiesOf(**ctx).type), devices->devices.size());
  auto bad = pomona::Matcher::Load(*ctx, "/nonexistent/model.safetensors");
  if (bad.ok() || bad.code() != pomona::ErrorCode::kFailed) return std::fprintf(stderr, "a missing model loaded\n"), 1;
  if (argc > 1) {
    auto m = pomona::Matcher::Load(*ctx, argv[1]);
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.error().c_str());
      return 1;
    }
    std::printf("loaded %s\n", argv[1]);
    if (MatchWithItself(**m)) return 1;
  }
  return TrackTwoCaptures(argc > 1 ? argv[1] : nullptr);
}
