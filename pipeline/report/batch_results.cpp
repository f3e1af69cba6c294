#include "pipeline/report/batch_results.h"

#include <fstream>
#include <nlohmann/json.hpp>

namespace pomona {

Result<std::unique_ptr<BatchResults>> BatchResults::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Fail(path + ": cannot read the batch results");
  auto r = std::unique_ptr<BatchResults>(new BatchResults);
  r->path_ = path;
  std::string line;
  for (size_t n = 1; std::getline(in, line); ++n) {
    const std::string where = path + ": line " + std::to_string(n) + ": ";
    if (in.eof() && !line.empty()) return Fail(where + "torn last line (no newline): rerun batch with --resume");
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) return Fail(where + "not a JSON object");
    try {
      Association a;
      for (const auto& m : j.at("matches"))
        a.matches.push_back({m.at("a_mask").get<int>(), m.at("b_mask").get<int>(), m.at("score").get<float>()});
      a.unmatched_a = j.at("unmatched_a").get<std::vector<int>>();
      a.unmatched_b = j.at("unmatched_b").get<std::vector<int>>();
      if (j.contains("method")) r->method_ = j["method"].get<std::string>();
      r->results_[{j.at("a").get<std::string>(), j.at("b").get<std::string>()}] = std::move(a);
    } catch (const nlohmann::json::exception& e) {
      return Fail(where + "not a batch result line (" + e.what() + ")");
    }
  }
  if (r->results_.empty()) return Fail(path + ": no result lines");
  return r;
}

std::optional<Association> BatchResults::Find(const std::string& a, const std::string& b) const {
  if (auto it = results_.find({a, b}); it != results_.end()) return it->second;
  auto rt = results_.find({b, a});
  if (rt == results_.end()) return std::nullopt;
  Association s;
  for (const Match& m : rt->second.matches) s.matches.push_back({m.b, m.a, m.score});
  s.unmatched_a = rt->second.unmatched_b, s.unmatched_b = rt->second.unmatched_a;
  return s;
}

Result<std::vector<Association>> BatchResults::Run(const std::vector<CloudPair>& pairs) {
  std::vector<Association> out;
  for (const auto& [ca, cb] : pairs) {
    auto na = names_.find(ca), nb = names_.find(cb);
    if (na == names_.end() || nb == names_.end()) return Fail(path_ + ": a pair of clouds that were not named");
    if (auto found = Find(na->second.first, nb->second.first)) {
      out.push_back(std::move(*found));
    } else {
      Association none;  // a same-date link (batch pairs are cross-day), or a pair batch did not run
      for (const auto& f : ca->fruitlets) none.unmatched_a.push_back(f.id);
      for (const auto& f : cb->fruitlets) none.unmatched_b.push_back(f.id);
      out.push_back(std::move(none));
      missing_ += na->second.second != nb->second.second;
    }
  }
  return out;
}

std::optional<float> BatchResults::Score(const std::string& a, const std::string& b, int a_mask, int b_mask) const {
  if (auto found = Find(a, b))
    for (const Match& m : found->matches)
      if (m.a == a_mask && m.b == b_mask) return m.score;
  return std::nullopt;
}

}  // namespace pomona
