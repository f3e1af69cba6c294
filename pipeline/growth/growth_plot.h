// The growth plot of a GrowthReport (growth.h): one panel per cluster, diameter (mm) against
// days since its first date, a line per fruitlet; persisting fruitlets in blue / green
// shades, predicted drops in red, unrated ones in grey.
#pragma once
#include <opencv2/core.hpp>
#include <string>

#include "pipeline/growth/growth.h"
#include "runtime/result.h"

namespace pomona {

cv::Mat3b DrawGrowthPlot(const GrowthReport& report);
// The plot as PNG, written to a temp sibling and renamed once complete.
Status WriteGrowthPlot(const std::string& path, const GrowthReport& report);

}  // namespace pomona
