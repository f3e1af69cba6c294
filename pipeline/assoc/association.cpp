#include "pipeline/assoc/association.h"
#include "pipeline/assoc/association_json.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

namespace pomona {

void CompleteUnmatched(Association& r, const std::vector<int>& ids_a, const std::vector<int>& ids_b) {
  std::set<int> used_a, used_b;
  for (const auto& m : r.matches) {
    used_a.insert(m.a);
    used_b.insert(m.b);
  }
  r.unmatched_a.clear();
  r.unmatched_b.clear();
  for (int id : ids_a)
    if (!used_a.count(id)) r.unmatched_a.push_back(id);
  for (int id : ids_b)
    if (!used_b.count(id)) r.unmatched_b.push_back(id);
}

nlohmann::json ToJson(const Association& r) {
  nlohmann::json j;
  j["matches"] = nlohmann::json::array();
  for (const auto& m : r.matches) j["matches"].push_back({{"a_mask", m.a}, {"b_mask", m.b}, {"score", m.score}});
  j["unmatched_a"] = r.unmatched_a;
  j["unmatched_b"] = r.unmatched_b;
  return j;
}

PairScore Score(const Association& r, const std::map<int, int>& fa, const std::map<int, int>& fb) {
  PairScore s;
  auto fruit = [](const std::map<int, int>& m, int id) {
    auto it = m.find(id);
    return it == m.end() ? -1 : it->second;
  };
  std::set<int> in_b;
  for (const auto& [id, f] : fb)
    if (f >= 0) in_b.insert(f);
  for (const auto& [id, f] : fa)
    if (f >= 0 && in_b.count(f)) ++s.truth;
  s.predicted = static_cast<int>(r.matches.size());
  for (const auto& m : r.matches) {
    const int x = fruit(fa, m.a);
    if (x >= 0 && x == fruit(fb, m.b)) ++s.correct;
  }
  s.precision = s.predicted ? static_cast<double>(s.correct) / s.predicted : 1.0;
  s.recall = s.truth ? static_cast<double>(s.correct) / s.truth : 1.0;
  s.f1 = (s.precision + s.recall) > 0 ? 2 * s.precision * s.recall / (s.precision + s.recall) : 0.0;
  return s;
}

void ScoreSummary::Add(const PairScore& s) {
  ++pairs;
  precision += s.precision;
  recall += s.recall;
  f1 += s.f1;
  predicted_ += s.predicted;
  correct_ += s.correct;
  truth_ += s.truth;
}

void ScoreSummary::Finish() {
  if (pairs) {
    precision /= pairs;
    recall /= pairs;
    f1 /= pairs;
  }
  micro_precision = predicted_ ? static_cast<double>(correct_) / predicted_ : 1.0;
  micro_recall = truth_ ? static_cast<double>(correct_) / truth_ : 1.0;
  micro_f1 = (micro_precision + micro_recall) > 0
                 ? 2 * micro_precision * micro_recall / (micro_precision + micro_recall) : 0.0;
}

}  // namespace pomona
