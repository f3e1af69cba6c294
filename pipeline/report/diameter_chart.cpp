#include "pipeline/report/diameter_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pipeline/report/html.h"

namespace pomona {
namespace {

const char* FateColour(Fate f) { return f == Fate::kPersist ? "#1f6f3f" : f == Fate::kDrop ? "#b02020" : "#888888"; }

std::string F(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `n` ticks over `span`.
double TickStep(double span, int n) {
  const double raw = std::max(span, 1e-9) / n, p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (raw <= m * p) return m * p;
  return 10 * p;
}

}  // namespace

std::string DiameterChartSvg(const GrowthReport& report, const std::vector<size_t>& fruitlets) {
  const double W = 640, H = 360, L = 56, R = 16, T = 16, B = 44;
  double dmax = 1, ymin = 1e9, ymax = -1e9;
  for (size_t i : fruitlets)
    for (const FruitletDate& d : report.fruitlets[i].dates) {
      dmax = std::max(dmax, d.day);
      if (d.diameter_mm) ymin = std::min(ymin, *d.diameter_mm), ymax = std::max(ymax, *d.diameter_mm);
    }
  if (ymin > ymax) ymin = 0, ymax = 10;
  const double ystep = TickStep(ymax - ymin, 5);
  ymin = std::floor(ymin / ystep) * ystep - (ymax == ymin ? ystep : 0);
  ymax = std::ceil(ymax / ystep) * ystep + (ymax == ymin ? ystep : 0);
  if (ymax <= ymin) ymax = ymin + ystep;
  auto X = [&](double day) { return L + (W - L - R) * day / dmax; };
  auto Y = [&](double mm) { return T + (H - T - B) * (1 - (mm - ymin) / (ymax - ymin)); };

  std::string s = "<svg class=\"diameter-chart\" width=\"" + F(W) +
                  "\" height=\"" + F(H) + "\" viewBox=\"0 0 " + F(W) + " " + F(H) +
                  "\" role=\"img\" aria-label=\"fruitlet diameters by day\">\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + F(W) + "\" height=\"" + F(H) + "\" fill=\"#ffffff\"/>\n";
  // Axes, grid and ticks.
  for (double y = ymin; y <= ymax + 1e-9; y += ystep)
    s += "<line x1=\"" + F(L) + "\" x2=\"" + F(W - R) + "\" y1=\"" + F(Y(y)) + "\" y2=\"" + F(Y(y)) +
         "\" stroke=\"#e4e4e4\"/><text x=\"" + F(L - 6) + "\" y=\"" + F(Y(y) + 4) +
         "\" font-size=\"11\" text-anchor=\"end\">" + F(y) + "</text>\n";
  const double xstep = std::max(1.0, TickStep(dmax, 8));
  for (double x = 0; x <= dmax + 1e-9; x += xstep)
    s += "<text x=\"" + F(X(x)) + "\" y=\"" + F(H - B + 16) + "\" font-size=\"11\" text-anchor=\"middle\">" +
         F(x) + "</text>\n";
  s += "<line x1=\"" + F(L) + "\" x2=\"" + F(L) + "\" y1=\"" + F(T) + "\" y2=\"" + F(H - B) + "\" stroke=\"#444\"/>";
  s += "<line x1=\"" + F(L) + "\" x2=\"" + F(W - R) + "\" y1=\"" + F(H - B) + "\" y2=\"" + F(H - B) + "\" stroke=\"#444\"/>\n";
  s += "<text x=\"" + F((L + W - R) / 2) + "\" y=\"" + F(H - 8) +
       "\" font-size=\"12\" text-anchor=\"middle\">days since the first date</text>\n";
  s += "<text transform=\"translate(14 " + F((T + H - B) / 2) +
       ") rotate(-90)\" font-size=\"12\" text-anchor=\"middle\">diameter (mm)</text>\n";

  for (size_t i : fruitlets) {
    const FruitletRecord& r = report.fruitlets[i];
    std::vector<std::pair<double, double>> pts;
    for (const FruitletDate& d : r.dates)
      if (d.diameter_mm) pts.push_back({d.day, *d.diameter_mm});
    if (pts.empty()) continue;
    const std::string colour = FateColour(r.fate), id = std::to_string(r.fruitlet);
    s += "<g class=\"fruitlet\" data-fruitlet=\"" + id + "\"><title>fruitlet " + id + ": " + ToString(r.fate) +
         (r.rate_mm_per_day ? ", " + html::Num(*r.rate_mm_per_day, 2) + " mm/day" : std::string()) + "</title>\n";
    s += "<polyline class=\"diameter-curve\" data-fruitlet=\"" + id + "\" fill=\"none\" stroke=\"" + colour +
         "\" stroke-width=\"1.6\" points=\"";
    for (const auto& [x, y] : pts) s += F(X(x)) + "," + F(Y(y)) + " ";
    s += "\"/>\n";
    for (const auto& [x, y] : pts)
      s += "<circle cx=\"" + F(X(x)) + "\" cy=\"" + F(Y(y)) + "\" r=\"2.5\" fill=\"" + colour + "\"/>";
    if (r.rate_mm_per_day && pts.size() >= 2) {
      // The least-squares line with the fitted slope: through the points' mean.
      double mx = 0, my = 0;
      for (const auto& [x, y] : pts) mx += x, my += y;
      mx /= pts.size(), my /= pts.size();
      const double x0 = pts.front().first, x1 = pts.back().first, k = *r.rate_mm_per_day;
      s += "<line class=\"growth-fit\" x1=\"" + F(X(x0)) + "\" y1=\"" + F(Y(my + k * (x0 - mx))) + "\" x2=\"" +
           F(X(x1)) + "\" y2=\"" + F(Y(my + k * (x1 - mx))) + "\" stroke=\"" + colour +
           "\" stroke-dasharray=\"4 3\" stroke-width=\"1\"/>";
    }
    s += "<text x=\"" + F(X(pts.back().first) + 4) + "\" y=\"" + F(Y(pts.back().second) + 4) +
         "\" font-size=\"10\" fill=\"" + colour + "\">" + id + "</text></g>\n";
  }
  return s + "</svg>";
}

}  // namespace pomona
