#include "pipeline/growth/growth_plot.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "pipeline/capture/file_util.h"
#include "pipeline/capture/image_file.h"

namespace pomona {

cv::Mat3b DrawGrowthPlot(const GrowthReport& r) {
  const int PW = 420, PH = 300, L = 50, R = 15, T = 34, B = 40;
  const int n = std::max<int>(1, static_cast<int>(r.clusters.size()));
  const int cols = std::min(n, 3), rows = (n + cols - 1) / cols;
  cv::Mat3b img(rows * PH, cols * PW, cv::Vec3b(255, 255, 255));
  const std::vector<cv::Scalar> palette = {{180, 119, 31}, {44, 160, 44}, {189, 103, 148}, {75, 86, 140},
                                           {194, 119, 227}, {34, 189, 188}, {207, 190, 23},  {127, 127, 127}};
  for (size_t k = 0; k < r.clusters.size(); ++k) {
    const ClusterSeries& c = r.clusters[k];
    const int ox = static_cast<int>(k % cols) * PW, oy = static_cast<int>(k / cols) * PH;
    double dmax = 1, ymin = 1e9, ymax = -1e9;
    int persist = 0, rated = 0;
    for (const FruitletRecord& f : r.fruitlets) {
      if (f.cluster != k) continue;
      rated += f.fate != Fate::kUnknown;
      persist += f.fate == Fate::kPersist;
      for (const FruitletDate& d : f.dates) {
        dmax = std::max(dmax, d.day);
        if (d.diameter_mm) ymin = std::min(ymin, *d.diameter_mm), ymax = std::max(ymax, *d.diameter_mm);
      }
    }
    if (ymin > ymax) ymin = 0, ymax = 10;
    ymin = std::floor(ymin - 0.5), ymax = std::ceil(ymax + 0.5);
    auto X = [&](double day) { return ox + L + static_cast<int>(day / dmax * (PW - L - R)); };
    auto Y = [&](double mm) { return oy + PH - B - static_cast<int>((mm - ymin) / (ymax - ymin) * (PH - T - B)); };
    cv::rectangle(img, {ox + L, oy + T}, {ox + PW - R, oy + PH - B}, {0, 0, 0});
    const int ystep = ymax - ymin > 12 ? 4 : ymax - ymin > 6 ? 2 : 1;
    for (int mm = static_cast<int>(ymin); mm <= ymax; mm += ystep) {
      cv::line(img, {ox + L, Y(mm)}, {ox + PW - R, Y(mm)}, {230, 230, 230});
      cv::putText(img, std::to_string(mm), {ox + L - 26, Y(mm) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    }
    for (int d = 0; d <= static_cast<int>(dmax); ++d)
      cv::putText(img, std::to_string(d), {X(d) - 4, oy + PH - B + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    cv::putText(img, "days since " + c.dates[0], {ox + PW / 2 - 60, oy + PH - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
    const std::string title = c.cluster + (c.tag_id >= 0 ? " tag " + std::to_string(c.tag_id) : "") + "  mm; fruit set " +
                              std::to_string(persist) + "/" + std::to_string(rated);
    cv::putText(img, title, {ox + L, oy + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    for (const FruitletRecord& f : r.fruitlets) {
      if (f.cluster != k) continue;
      const cv::Scalar colour = f.fate == Fate::kDrop      ? cv::Scalar(40, 40, 220)
                                : f.fate == Fate::kUnknown ? cv::Scalar(170, 170, 170)
                                                           : palette[(f.fruitlet - 1) % palette.size()];
      cv::Point prev(-1, -1);
      for (const FruitletDate& d : f.dates) {
        if (!d.diameter_mm) continue;
        const cv::Point p(X(d.day), Y(*d.diameter_mm));
        cv::circle(img, p, 3, colour, cv::FILLED, cv::LINE_AA);
        if (prev.x >= 0) cv::line(img, prev, p, colour, 2, cv::LINE_AA);
        prev = p;
      }
      if (prev.x >= 0)
        cv::putText(img, std::to_string(f.fruitlet) + (f.fate == Fate::kDrop ? " drop" : ""), prev + cv::Point(5, 4),
                    cv::FONT_HERSHEY_SIMPLEX, 0.38, colour, 1, cv::LINE_AA);
    }
  }
  return img;
}

Status WriteGrowthPlot(const std::string& path, const GrowthReport& report) {
  return WritePng(path, DrawGrowthPlot(report));
}

}  // namespace pomona
