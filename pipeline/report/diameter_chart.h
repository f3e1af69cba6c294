// The diameter curves of one cluster as inline SVG: diameter (mm) against days since the
// cluster's first date, one <polyline class="diameter-curve" data-fruitlet="N"> per fruitlet
// with at least one measured diameter (a dot per date), its fitted growth rate as a dashed
// line, coloured by fate as `pomona growth --plot` colours it (persist green, drop red,
// unrated grey).
#pragma once
#include <string>
#include <vector>

#include "pipeline/growth/growth.h"

namespace pomona {

// `fruitlets`: indices into report.fruitlets, all of one cluster.
std::string DiameterChartSvg(const GrowthReport& report, const std::vector<size_t>& fruitlets);

}  // namespace pomona
