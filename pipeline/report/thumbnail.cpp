#include "pipeline/report/thumbnail.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "pomona/capture.h"
#include "pipeline/capture/file_util.h"
#include "pipeline/capture/image_file.h"
#include "pipeline/report/html.h"

namespace pomona {
namespace {

// Distinct, readable colours for labelled fruitlets (BGR for OpenCV, hex for SVG).
const cv::Scalar kBgr[] = {{230, 159, 0}, {0, 114, 178}, {115, 158, 0}, {0, 94, 213}, {167, 121, 204}, {66, 228, 240}};
const char* kHex[] = {"#0072b2", "#e69f00", "#009e73", "#d55e00", "#cc79a7", "#f0e442"};
constexpr int kColours = 6;

int ColourOf(const std::string& label) {
  int n = 0;
  for (char c : label) n = n * 31 + c;
  return ((n % kColours) + kColours) % kColours;
}

}  // namespace

Status WriteCaptureThumbnail(const std::string& capture_dir, const std::map<int, std::string>& labels,
                             const std::string& path, int width) {
  POMONA_ASSIGN(Capture c, Capture::Load(capture_dir, /*load_images=*/false));
  const std::string left_path = capture_dir + "/left.png";
  POMONA_ASSIGN(const cv::Mat3b img, ReadImage(left_path));
  if (c.masks.empty()) return Fail(capture_dir + ": the capture has no masks to draw");
  cv::Rect box = c.masks.front().bbox;
  for (const Mask& m : c.masks) box |= m.bbox;
  const int margin = std::max(16, std::max(box.width, box.height) / 5);
  box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
        cv::Rect(0, 0, img.cols, img.rows);
  const double scale = double(width) / box.width;
  cv::Mat3b out;
  cv::resize(img(box), out, cv::Size(width, std::max(1, int(std::lround(box.height * scale)))), 0, 0, cv::INTER_AREA);
  for (const Mask& m : c.masks) {
    auto it = labels.find(m.id);
    const cv::Scalar colour = it == labels.end() ? cv::Scalar(160, 160, 160) : kBgr[ColourOf(it->second)];
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(m.FullFrame()(box).clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (auto& ct : contours)
      for (auto& p : ct) p = cv::Point(int(std::lround(p.x * scale)), int(std::lround(p.y * scale)));
    cv::drawContours(out, contours, -1, colour, 2, cv::LINE_AA);
    if (it == labels.end()) continue;
    const cv::Rect b = m.bbox & box;
    const cv::Point at(int((b.x - box.x + b.width / 2) * scale), int((b.y - box.y + b.height / 2) * scale));
    int base = 0;
    const cv::Size ts = cv::getTextSize(it->second, cv::FONT_HERSHEY_SIMPLEX, 0.6, 2, &base);
    const cv::Point o(at.x - ts.width / 2, at.y + ts.height / 2);
    cv::putText(out, it->second, o, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 4, cv::LINE_AA);
    cv::putText(out, it->second, o, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  }
  auto jpg = EncodeJpeg(out, 85);
  if (!jpg.ok()) return Fail(path + ": " + jpg.error());
  return WriteFileAtomic(path, *jpg);
}

std::string CloudThumbnailSvg(const ClusterCloud& cloud, const std::map<int, std::string>& labels, int width) {
  float x0 = std::numeric_limits<float>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Fruitlet& f : cloud.fruitlets)
    for (const auto& p : f.points) {
      const Eigen::Vector3f q = p + cloud.offset;
      x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
    }
  if (x0 > x1) x0 = y0 = 0, x1 = y1 = 1;
  const float pad = 0.15f * std::max({x1 - x0, y1 - y0, 1e-3f});
  x0 -= pad, y0 -= pad, x1 += pad, y1 += pad;
  const double s = width / double(x1 - x0);
  const int height = std::max(1, int(std::lround((y1 - y0) * s)));
  char buf[160];
  std::snprintf(buf, sizeof buf, "<svg class=\"thumbnail\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\">", width,
                height, width, height);
  std::string o = buf;
  o += "<rect width=\"100%\" height=\"100%\" fill=\"#f7f7f2\"/>";
  for (const Fruitlet& f : cloud.fruitlets) {
    auto it = labels.find(f.id);
    const char* colour = it == labels.end() ? "#aaaaaa" : kHex[ColourOf(it->second)];
    // At most ~400 dots a fruitlet keeps the page light; the outline is what the eye needs.
    const size_t step = std::max<size_t>(1, f.points.size() / 400);
    for (size_t i = 0; i < f.points.size(); i += step) {
      const Eigen::Vector3f q = f.points[i] + cloud.offset;
      std::snprintf(buf, sizeof buf, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"1.2\" fill=\"%s\"/>", (q.x() - x0) * s,
                    (q.y() - y0) * s, colour);
      o += buf;
    }
    if (it == labels.end() || f.points.empty()) continue;
    const Eigen::Vector3f c = f.Centroid() + cloud.offset;
    std::snprintf(buf, sizeof buf,
                  "<text x=\"%.1f\" y=\"%.1f\" font-size=\"14\" font-weight=\"bold\" text-anchor=\"middle\" "
                  "stroke=\"#000\" stroke-width=\"3\" paint-order=\"stroke\" fill=\"#fff\">",
                  (c.x() - x0) * s, (c.y() - y0) * s + 5);
    o += buf + html::Escape(it->second) + "</text>";
  }
  return o + "</svg>";
}

}  // namespace pomona
