// The result of associating two captures A (earlier) and B, as every method returns it,
// and the per-pair precision / recall / F1 against ground truth.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace pomona {

struct Match {
  int a = -1, b = -1;  // detection ids in A and B
  float score = 0.f;   // method-specific confidence (probability, or -distance in mm)
};

struct Association {
  std::vector<Match> matches;
  std::vector<int> unmatched_a, unmatched_b;
};

// Fills unmatched_a/b with every detection of A/B that no match uses.
void CompleteUnmatched(Association& r, const std::vector<int>& ids_a, const std::vector<int>& ids_b);

// Per pair, as the paper reports it: precision = correct / predicted matches, recall =
// correct / true matches (pairs of detections with the same fruitlet id >= 0). An empty
// denominator counts as 1 (nothing to find, or nothing claimed), and F1 = 0 when P + R = 0.
struct PairScore {
  int predicted = 0, correct = 0, truth = 0;
  double precision = 1, recall = 1, f1 = 1;
};
PairScore Score(const Association& r, const std::map<int, int>& fruitlet_a, const std::map<int, int>& fruitlet_b);

// Mean-per-pair P/R/F1 plus micro totals.
struct ScoreSummary {
  int pairs = 0;
  double precision = 0, recall = 0, f1 = 0;              // mean per pair
  double micro_precision = 0, micro_recall = 0, micro_f1 = 0;
  void Add(const PairScore& s);
  void Finish();
 private:
  long predicted_ = 0, correct_ = 0, truth_ = 0;
};

}  // namespace pomona
