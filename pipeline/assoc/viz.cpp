#include "pipeline/assoc/viz.h"

#include <map>
#include <opencv2/imgproc.hpp>

namespace pomona {
namespace {

const cv::Scalar kPlain(255, 220, 0), kTrue(60, 200, 60), kFalse(40, 40, 230), kMissed(0, 150, 255);

std::map<int, cv::Point> DrawMasks(cv::Mat3b view, const Capture& c, int dx) {
  std::map<int, cv::Point> centre;
  for (const auto& m : c.masks) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(m.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, m.bbox.tl());
    for (auto& ct : contours)
      for (auto& p : ct) p.x += dx;
    cv::drawContours(view, contours, -1, cv::Scalar(255, 255, 255), 2);
    const cv::Moments mo = cv::moments(m.mask, true);
    cv::Point p = mo.m00 > 0 ? m.bbox.tl() + cv::Point(static_cast<int>(mo.m10 / mo.m00), static_cast<int>(mo.m01 / mo.m00))
                             : (m.bbox.tl() + m.bbox.br()) / 2;
    p.x += dx;
    centre[m.id] = p;
    cv::putText(view, std::to_string(m.id), p + cv::Point(m.bbox.width / 2 + 4, -m.bbox.height / 2), cv::FONT_HERSHEY_SIMPLEX,
                0.9, cv::Scalar(255, 255, 255), 2);
  }
  return centre;
}

void Dashed(cv::Mat3b img, cv::Point a, cv::Point b, const cv::Scalar& colour) {
  const double len = cv::norm(b - a);
  for (double t = 0; t < len; t += 24) {
    const double t1 = std::min(len, t + 12);
    cv::line(img, a + (b - a) * (t / len), a + (b - a) * (t1 / len), colour, 3);
  }
}

}  // namespace

cv::Mat3b DrawAssociation(const Capture& a, const Capture& b, const Association& r) {
  const int h = std::max(a.left.rows, b.left.rows);
  cv::Mat3b out(h, a.left.cols + b.left.cols, cv::Vec3b(0, 0, 0));
  a.left.copyTo(out(cv::Rect(0, 0, a.left.cols, a.left.rows)));
  b.left.copyTo(out(cv::Rect(a.left.cols, 0, b.left.cols, b.left.rows)));
  auto ca = DrawMasks(out, a, 0), cb = DrawMasks(out, b, a.left.cols);
  const bool labelled = a.labels && b.labels;
  std::map<int, int> claimed;
  for (const auto& m : r.matches) {
    if (!ca.count(m.a) || !cb.count(m.b)) continue;
    cv::Scalar colour = kPlain;
    if (labelled) {
      const int fa = a.labels->FruitletOf(m.a), fb = b.labels->FruitletOf(m.b);
      colour = (fa >= 0 && fa == fb) ? kTrue : kFalse;
    }
    cv::line(out, ca[m.a], cb[m.b], colour, 3);
    claimed[m.a] = m.b;
  }
  if (labelled) {  // true matches the method missed
    for (const auto& [ida, fa] : a.labels->detection_fruitlet) {
      if (fa < 0) continue;
      for (const auto& [idb, fb] : b.labels->detection_fruitlet) {
        if (fb != fa || !ca.count(ida) || !cb.count(idb)) continue;
        auto it = claimed.find(ida);
        if (it == claimed.end() || it->second != idb) Dashed(out, ca[ida], cb[idb], kMissed);
      }
    }
  }
  return out;
}

}  // namespace pomona
