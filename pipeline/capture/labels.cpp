#include "pomona/labels.h"

#include "pipeline/capture/json_util.h"

namespace pomona {

int Labels::FruitletOf(int detection_id) const {
  auto it = detection_fruitlet.find(detection_id);
  return it == detection_fruitlet.end() ? -1 : it->second;
}

const FruitletTruth* Labels::Truth(int fruitlet_id) const {
  for (const auto& f : fruitlets)
    if (f.fruitlet_id == fruitlet_id) return &f;
  return nullptr;
}

Result<Labels> ReadLabels(const std::string& path) {
  POMONA_ASSIGN(nlohmann::json j, ReadJson(path));
  return JsonGuard<Labels>(path, [&]() -> Result<Labels> {
    Labels l;
    for (const auto& d : j.at("detections")) l.detection_fruitlet[JsonGet<int>(d.at("id"))] = JsonGet<int>(d.at("fruitlet_id"));
    l.gt_disparity = j.value("gt_disparity", std::string());
    l.growth_day = j.value("growth_day", 0.0);
    if (j.contains("fruitlets")) {
      for (const auto& f : j["fruitlets"]) {
        FruitletTruth t;
        t.fruitlet_id = JsonGet<int>(f.at("fruitlet_id"));
        const auto& c = f.at("centre_m");  // references: copying a deeply nested value recurses
        t.centre_m = {c.at(0).get<double>(), c.at(1).get<double>(), c.at(2).get<double>()};
        t.diameter_mm = f.at("diameter_mm").get<double>();
        const auto& a = f.at("semi_axes_m");
        t.semi_axes_m = {a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>()};
        const auto& r = f.at("rotation");
        if (r.size() != 9) return Fail(path + ": fruitlet " + std::to_string(t.fruitlet_id) + ": rotation needs 9 numbers");
        for (int k = 0; k < 9; ++k) t.rotation.val[k] = r[k].get<double>();
        t.present = f.value("present", true);
        t.drops = f.value("drops", false);
        t.visible_pixels = JsonGet<int>(f.value("visible_pixels", nlohmann::json(0)));
        t.unoccluded_pixels = JsonGet<int>(f.value("unoccluded_pixels", nlohmann::json(0)));
        t.detected = f.value("detected", false);
        if (f.contains("lobes"))
          for (const auto& lb : f.at("lobes")) {
            const auto& c = lb.at("centre_m");
            const auto& a = lb.at("semi_axes_m");
            t.lobes.push_back({{c.at(0).get<double>(), c.at(1).get<double>(), c.at(2).get<double>()},
                               {a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>()}});
          }
        l.fruitlets.push_back(t);
      }
    }
    return l;
  });
}

Status WriteLabels(const std::string& path, const Labels& l) {
  nlohmann::json j;
  auto det = nlohmann::json::array();
  for (auto [id, f] : l.detection_fruitlet) det.push_back({{"id", id}, {"fruitlet_id", f}});
  j["detections"] = det;
  if (!l.gt_disparity.empty()) j["gt_disparity"] = l.gt_disparity;
  if (!l.fruitlets.empty()) {
    j["growth_day"] = l.growth_day;
    auto arr = nlohmann::json::array();
    for (const auto& t : l.fruitlets) {
      auto rot = nlohmann::json::array();
      for (double v : t.rotation.val) rot.push_back(v);
      nlohmann::json e = {{"fruitlet_id", t.fruitlet_id},
                     {"centre_m", {t.centre_m.x, t.centre_m.y, t.centre_m.z}},
                     {"diameter_mm", t.diameter_mm},
                     {"semi_axes_m", {t.semi_axes_m[0], t.semi_axes_m[1], t.semi_axes_m[2]}},
                     {"rotation", rot},
                     {"present", t.present},
                     {"drops", t.drops},
                     {"visible_pixels", t.visible_pixels},
                     {"unoccluded_pixels", t.unoccluded_pixels},
                     {"detected", t.detected}};
      if (!t.lobes.empty()) {
        auto lobes = nlohmann::json::array();
        for (const auto& lb : t.lobes)
          lobes.push_back({{"centre_m", {lb.centre_m.x, lb.centre_m.y, lb.centre_m.z}},
                           {"semi_axes_m", {lb.semi_axes_m[0], lb.semi_axes_m[1], lb.semi_axes_m[2]}}});
        e["lobes"] = lobes;
      }
      arr.push_back(e);
    }
    j["fruitlets"] = arr;
  }
  return WriteJson(path, j);
}

}  // namespace pomona
