// A season store read back as `pomona growth` sees a season: the captures (clouds rebuilt from
// the stored points), their clusters, and one track per persistent fruitlet (in number order),
// so growth rates and drop / persist come from the tracker's ids rather than re-association.
#pragma once
#include <map>
#include <utility>
#include <vector>

#include "pipeline/growth/tracks.h"
#include "pipeline/track/store.h"

namespace pomona {

struct StoredSeason {
  std::vector<ClusterCloud> clouds;          // per capture
  std::vector<GrowthCapture> captures;       // cloud points into `clouds`
  std::vector<ClusterSeries> clusters;
  std::vector<std::vector<Track>> tracks;    // per cluster, fruitlet number n at [n - 1]
  // (capture index, mask) -> the association score stored with the observation (0: seen first there).
  std::map<std::pair<size_t, int>, float> scores;
};

Result<StoredSeason> ReadSeason(SeasonStore& store);
// The same from a store file, which must exist (Open would create an empty one).
Result<StoredSeason> ReadSeason(const std::string& path);

}  // namespace pomona
