// The assignment rules on the host, re-choosing one pair's matches from its log assignment
// (PairMatches::log_assign, the model's (T+1)^2 layout): where the device's mutual argmax is not
// the answer (the optimal rule; a log assignment averaged over views, Matcher::Run).
#pragma once
#include <cstdint>

#include "pomona/matcher_config.h"

namespace pomona {

// assignment "mutual" (model.py filter_matches): i and j match where each is the other's
// argmax over the valid block (first index on ties) and exp(P_ij) > threshold.
void MutualMatches(PairMatches& r, uint64_t T, float threshold);
// assignment "optimal" (model.py assign_matches): the one-to-one assignment of largest total
// over the valid block, each pair kept where exp(P_ij) > threshold.
void OptimalMatches(PairMatches& r, uint64_t T, float threshold);

}  // namespace pomona
