// Multi-object tracking measures of persistent fruitlet ids against the truth (labels.json),
// over captures replayed in order. Detections are given (the masks), so each detection carries
// its true fruitlet and the id the tracker gave it, and no spatial matching is needed:
//   IDF1       2 IDTP / (true detections + detections with an id), IDTP from the one-to-one
//              matching of true fruitlets to ids (per cluster) that maximises the detections
//              they share (Ristani et al. 2016); IDP, IDR likewise
//   ID switch  a true fruitlet whose id differs from the id it had at its previous detection
//   fragments  per true fruitlet, the distinct ids it was given, minus one, summed
//   misses     true detections without an id; false ids: ids given to false detections
//   MOTA       1 - (misses + false ids + switches) / true detections
// Only detections in the association problem are counted (those with a cloud, as `eval` does).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace pomona {

struct MotDetection {
  int truth = -1;    // true fruitlet (-1: a false detection)
  int64_t id = 0;    // persistent id given (0: none)
};

struct MotFrame {
  std::string cluster;  // ids and true fruitlets are matched within a cluster
  std::vector<MotDetection> detections;
};

struct MotSummary {
  long truth = 0, predicted = 0, idtp = 0;
  double idf1 = 0, idp = 0, idr = 0;
  long id_switches = 0, fragments = 0, misses = 0, false_ids = 0;
  double mota = 0;
  long true_fruitlets = 0, ids = 0;
};

// frames in replay order.
MotSummary ScoreTracks(const std::vector<MotFrame>& frames);

}  // namespace pomona
