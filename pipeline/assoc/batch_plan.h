// How `pomona batch` cuts a run's pairs into device submissions.
#pragma once
#include <cstddef>
#include <utility>
#include <vector>

#include "pipeline/capture/dataset.h"

namespace pomona {

// Batches [b0, b1) of about `batch` pairs, each ended where the next pair's cluster (the pairs'
// connected component of captures) changes, up to 1.5 x batch: a capture's fruitlets are then
// encoded in one batch only, whichever worker takes it (each worker caches its own).
std::vector<std::pair<size_t, size_t>> Batches(const std::vector<Pair>& pairs, size_t batch);

}  // namespace pomona
