// Track-level association: which persistent fruitlet each fruitlet of a new capture B is.
//
// B is matched by the pairwise associator against each of the cluster's recent captures (the
// history, newest first; one Associator::Run batch). Every match (fruitlet a of history
// capture h -> fruitlet b of B) votes for a's persistent id with its score; per (b, id) the
// votes are summed, and the Hungarian step picks the one-to-one assignment of B's fruitlets to
// ids with the largest total. A fruitlet of B that no match reaches gets a new id. So a
// fruitlet missed in the latest capture, or seen there from a side that did not match, is still
// recognised through an earlier one; and where the captures disagree, the majority wins.
// With a history of one capture this is chained pairwise association (the baseline).
#pragma once
#include <cstdint>
#include <map>
#include <vector>

#include "pipeline/assoc/associator.h"

namespace pomona {

struct HistoryCapture {
  const ClusterCloud* cloud = nullptr;
  std::map<int, int64_t> fruitlet_of;  // mask id -> persistent id (masks with one)
};

struct TrackMatch {
  int mask = -1;
  int64_t fruitlet = 0;  // 0: new
  float score = 0;       // summed votes for the chosen id (0 when new)
  int votes = 0;         // history captures that matched it to that id
};

// From the associations (associations[h] = history[h] -> B) to B's ids: one TrackMatch per
// fruitlet of B with a cloud, in mask order.
// An id whose summed votes stay below min_score is not given (the fruitlet gets a new id).
std::vector<TrackMatch> AssignTrackIds(const ClusterCloud& b, const std::vector<HistoryCapture>& history,
                                       const std::vector<Association>& associations, double min_score = 0);

// Runs the associator on (history[h], B) for every h, then AssignTrackIds.
Result<std::vector<TrackMatch>> AssociateWithTrack(const ClusterCloud& b, const std::vector<HistoryCapture>& history,
                                                   Associator& associator, double min_score = 0);

}  // namespace pomona
