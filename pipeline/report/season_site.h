// `pomona report`: a season as a static site that opens from the disk (no server, no script,
// nothing fetched from outside its folder). index.html holds the season overview (clusters,
// dates, fruitlets tracked, fruit set, drop rate), a table of clusters and a table of every
// fruitlet with its fate; cluster-<n>.html per cluster its captures by date (a thumbnail with
// each fruitlet's id), the matches between consecutive dates, and the diameter curves with
// fitted growth rates (diameter_chart.h). The folder is written beside `out_dir` and renamed
// over it once complete.
#pragma once
#include <map>
#include <string>
#include <utility>

#include "pipeline/growth/growth.h"
#include "runtime/result.h"

namespace pomona {

struct SeasonSiteInput {
  const GrowthReport* report = nullptr;
  std::string source;        // what it was made from, shown on every page
  std::string captures_dir;  // capture folders by name, for image thumbnails ("" or missing: from the clouds)
  // (capture index, mask id) -> the score of the match that linked it to the earlier date.
  std::map<std::pair<size_t, int>, float> scores;
};

// The key a cluster goes by on the pages: "tag N" or "cluster ID".
std::string SiteClusterKey(const ClusterSeries& c);

Status WriteSeasonSite(const SeasonSiteInput& in, const std::string& out_dir);

}  // namespace pomona
