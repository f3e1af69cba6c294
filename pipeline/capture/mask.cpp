#include "pomona/mask.h"

#include <opencv2/imgproc.hpp>

#include "pipeline/capture/json_util.h"
#include "pipeline/capture/rle.h"

namespace pomona {

std::vector<cv::Point> Mask::Pixels() const {
  std::vector<cv::Point> px;
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* row = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (row[x]) px.emplace_back(bbox.x + x, bbox.y + y);
  }
  return px;
}

int Mask::Area() const { return mask.empty() ? 0 : cv::countNonZero(mask); }

bool Mask::BoxInImage() const {
  return (bbox & cv::Rect(0, 0, image.width, image.height)) == bbox && mask.size() == bbox.size();
}

cv::Mat1b Mask::FullFrame() const {
  cv::Mat1b full = cv::Mat1b::zeros(image);
  const cv::Rect inside = bbox & cv::Rect(0, 0, image.width, image.height);
  if (!mask.empty() && inside.area() > 0) mask(inside - bbox.tl()).copyTo(full(inside));
  return full;
}

Mask Mask::FromFullFrame(int id, const cv::Mat1b& full, float score) {
  Mask m;
  m.id = id;
  m.score = score;
  m.image = full.size();
  m.bbox = cv::boundingRect(full);
  m.mask = cv::Mat1b(m.bbox.size());
  if (m.bbox.area() > 0) m.mask.setTo(0), m.mask.setTo(255, full(m.bbox) != 0);
  return m;
}

Result<std::vector<Mask>> ReadMasks(const std::string& path, int width, int height) {
  POMONA_ASSIGN(nlohmann::json j, ReadJson(path));
  return JsonGuard<std::vector<Mask>>(path, [&]() -> Result<std::vector<Mask>> {
    // COCO files keep detections under "annotations"; a bare list is accepted too.
    const nlohmann::json& list = j.is_object() ? j.at("annotations") : j;
    if (!list.is_array()) return Fail(path + ": masks.json must be a list of instances (or {annotations: [...]})");
    std::vector<Mask> out;
    for (const auto& a : list) {
      Mask m;
      m.id = JsonGet<int>(a.at("id"));
      const std::string who = path + ": mask id " + std::to_string(m.id);
      if (a.contains("score")) m.score = a["score"].get<float>();
      const auto& seg = a.at("segmentation");
      Rle rle;
      rle.height = JsonGet<int>(seg.at("size").at(0));
      rle.width = JsonGet<int>(seg.at("size").at(1));
      if ((width > 0 && rle.width != width) || (height > 0 && rle.height != height))
        return Fail(who + ": RLE size " + std::to_string(rle.height) + "x" + std::to_string(rle.width) +
                    " does not match the " + std::to_string(height) + "x" + std::to_string(width) + " image");
      const auto& counts = seg.at("counts");
      if (counts.is_string()) {
        auto c = RleFromString(counts.get<std::string>());
        if (!c.ok()) return Fail(who + ": " + c.error());
        rle.counts = std::move(*c);
      } else {
        for (const auto& c : counts) {
          long long v = JsonGet<long long>(c);
          if (v < 0) return Fail(who + ": RLE has a negative run");
          if (v > static_cast<long long>(kMaxRlePixels))
            return Fail(who + ": RLE run of " + std::to_string(v) + " pixels is longer than any image (" +
                        std::to_string(kMaxRlePixels) + ")");
          rle.counts.push_back(static_cast<uint32_t>(v));
        }
      }
      auto dec = DecodeRleBox(rle, &m.bbox);
      if (!dec.ok()) return Fail(who + ": " + dec.error());
      m.mask = std::move(*dec);
      m.image = cv::Size(rle.width, rle.height);
      for (const auto& o : out)
        if (o.id == m.id) return Fail(who + ": duplicate mask id");
      out.push_back(std::move(m));
    }
    return out;
  });
}

Status WriteMasks(const std::string& path, const std::vector<Mask>& masks, bool compressed) {
  auto arr = nlohmann::json::array();
  for (const auto& m : masks) {
    Rle r = EncodeRle(m.FullFrame());
    nlohmann::json seg = {{"size", {r.height, r.width}}};
    if (compressed) seg["counts"] = RleToString(r.counts);
    else seg["counts"] = r.counts;
    const cv::Rect b = cv::boundingRect(m.mask) + m.bbox.tl();
    arr.push_back({{"id", m.id},
                   {"category_id", 1},
                   {"bbox", {b.x, b.y, b.width, b.height}},
                   {"area", cv::countNonZero(m.mask)},
                   {"score", m.score},
                   {"iscrowd", 0},
                   {"segmentation", seg}});
  }
  return WriteJson(path, arr, -1);
}

}  // namespace pomona
