// ICP-Assoc and Desc-Assoc behind the Associator interface (pairs spread over threads), and the
// baselines' parameters read from an optional JSON file.
#include <algorithm>
#include <atomic>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "pipeline/baselines/baselines.h"

namespace pomona {
namespace {

// One associator for any per-pair baseline function.
class PerPairAssociator : public Associator {
 public:
  using Fn = std::function<Association(const ClusterCloud&, const ClusterCloud&)>;
  PerPairAssociator(std::string name, Fn fn, int threads) : name_(std::move(name)), fn_(std::move(fn)), threads_(threads) {}
  std::string name() const override { return name_; }
  Result<std::vector<Association>> Run(const std::vector<CloudPair>& pairs) override {
    std::vector<Association> out(pairs.size());
    ParallelFor(pairs.size(), threads_, [&](size_t i) { out[i] = fn_(*pairs[i].first, *pairs[i].second); });
    return out;
  }

 private:
  std::string name_;
  Fn fn_;
  int threads_;
};

// Reads the JSON object at `path` ("" = defaults) and lets `read` take the fields it knows.
template <typename P>
Result<P> LoadParams(const std::string& path, const char* what, void (*read)(const nlohmann::json&, P&)) {
  P p;
  if (path.empty()) return p;
  std::ifstream f(path);
  if (!f) return Fail(path + ": cannot open " + what + " parameter file");
  try {
    read(nlohmann::json::parse(f), p);
  } catch (const std::exception& e) {
    return Fail(path + ": not a valid " + what + " parameter JSON (" + std::string(e.what()).substr(0, 100) + ")");
  }
  return p;
}

}  // namespace

void ParallelFor(size_t n, int threads, const std::function<void(size_t)>& fn) {
  const unsigned t = threads > 0 ? static_cast<unsigned>(threads) : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < std::min<size_t>(t, n); ++k)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < n;) fn(i);
    });
  for (auto& th : pool) th.join();
}

Result<IcpAssocParams> LoadIcpParams(const std::string& path) {
  return LoadParams<IcpAssocParams>(path, "ICP", [](const nlohmann::json& j, IcpAssocParams& p) {
    p.voxel_m = j.value("voxel_m", p.voxel_m);
    p.coarse_distance_m = j.value("coarse_distance_m", p.coarse_distance_m);
    p.fine_distance_m = j.value("fine_distance_m", p.fine_distance_m);
    p.max_iterations = j.value("max_iterations", p.max_iterations);
    p.reject_m = j.value("reject_m", p.reject_m);
  });
}

Result<DescAssocParams> LoadDescParams(const std::string& path) {
  return LoadParams<DescAssocParams>(path, "Desc-Assoc", [](const nlohmann::json& j, DescAssocParams& p) {
    p.w_position = j.value("w_position", p.w_position);
    p.w_histogram = j.value("w_histogram", p.w_histogram);
    p.w_spread = j.value("w_spread", p.w_spread);
    p.max_cost = j.value("max_cost", p.max_cost);
    p.bin_deg = j.value("bin_deg", p.bin_deg);
    p.volume_margin_m = j.value("volume_margin_m", p.volume_margin_m);
  });
}

Result<FeatAssocParams> LoadFeatParams(const std::string& path) {
  return LoadParams<FeatAssocParams>(path, "Feat-Assoc", [](const nlohmann::json& j, FeatAssocParams& p) {
    p.ratio = j.value("ratio", p.ratio);
    p.ransac_px = j.value("ransac_px", p.ransac_px);
    p.min_votes = j.value("min_votes", p.min_votes);
    p.max_features = j.value("max_features", p.max_features);
    p.margin_px = j.value("margin_px", p.margin_px);
    p.contrast = j.value("contrast", p.contrast);
    p.dense_step_px = j.value("dense_step_px", p.dense_step_px);
    p.dense_size_px = j.value("dense_size_px", p.dense_size_px);
  });
}

std::unique_ptr<Associator> MakeIcpAssociator(const IcpAssocParams& p, int threads) {
  return std::make_unique<PerPairAssociator>(
      "icp", [p](const ClusterCloud& a, const ClusterCloud& b) { return IcpAssoc(a, b, p).association; }, threads);
}

std::unique_ptr<Associator> MakeDescAssociator(const DescAssocParams& p, int threads) {
  return std::make_unique<PerPairAssociator>(
      "desc", [p](const ClusterCloud& a, const ClusterCloud& b) { return DescAssoc(a, b, p); }, threads);
}

}  // namespace pomona
