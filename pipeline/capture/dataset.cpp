#include "pipeline/capture/dataset.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "pipeline/capture/json_util.h"

namespace fs = std::filesystem;

namespace pomona {

Result<std::vector<Pair>> ReadPairs(const std::string& path) {
  POMONA_ASSIGN(nlohmann::json j, ReadJson(path));
  return JsonGuard<std::vector<Pair>>(path, [&]() -> Result<std::vector<Pair>> {
    if (!j.is_array()) return Fail(path + ": pairs.json must be a list of {a, b, day_gap, split}");
    std::vector<Pair> pairs;
    for (size_t i = 0; i < j.size(); ++i) {
      Pair p;
      p.a = j[i].at("a").get<std::string>();
      p.b = j[i].at("b").get<std::string>();
      p.day_gap = JsonGet<int>(j[i].at("day_gap"));
      p.split = j[i].at("split").get<std::string>();
      const std::string who = path + ": pair " + std::to_string(i) + " (" + p.a + ", " + p.b + ")";
      if (p.split != "train" && p.split != "val" && p.split != "test")
        return Fail(who + ": split '" + p.split + "' is not train, val or test");
      if (p.day_gap <= 0) return Fail(who + ": day_gap " + std::to_string(p.day_gap) + " is not positive");
      pairs.push_back(std::move(p));
    }
    return pairs;
  });
}

Status WritePairs(const std::string& path, const std::vector<Pair>& pairs) {
  auto arr = nlohmann::json::array();
  for (const auto& p : pairs) arr.push_back({{"a", p.a}, {"b", p.b}, {"day_gap", p.day_gap}, {"split", p.split}});
  return WriteJson(path, arr);
}

Result<Dataset> Dataset::Load(const std::string& dir) {
  if (!fs::is_directory(dir)) return Fail(dir + ": dataset folder does not exist");
  Dataset d;
  d.dir = dir;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory() && fs::exists(e.path() / "capture.json")) d.captures.push_back(e.path().filename().string());
  if (ec) return Fail(dir + ": cannot list: " + ec.message());
  std::sort(d.captures.begin(), d.captures.end());
  const std::string pairs_path = (fs::path(dir) / "pairs.json").string();
  POMONA_ASSIGN(d.pairs, ReadPairs(pairs_path));
  const std::set<std::string> have(d.captures.begin(), d.captures.end());
  for (size_t i = 0; i < d.pairs.size(); ++i) {
    for (const std::string* n : {&d.pairs[i].a, &d.pairs[i].b})
      if (!have.count(*n))
        return Fail(pairs_path + ": pair " + std::to_string(i) + " names capture '" + *n +
                    "', which is not in the dataset (no " + *n + "/capture.json)");
  }
  return d;
}

Result<Capture> Dataset::LoadCapture(const std::string& name, bool load_images) const {
  return Capture::Load((fs::path(dir) / name).string(), load_images);
}

Result<Capture> Dataset::LoadCapture(const std::string& name, const CaptureFiles& files) const {
  return Capture::Load((fs::path(dir) / name).string(), files);
}

std::vector<Pair> Dataset::PairsOfSplit(const std::string& split) const {
  std::vector<Pair> out;
  for (const auto& p : pairs)
    if (p.split == split) out.push_back(p);
  return out;
}

}  // namespace pomona
