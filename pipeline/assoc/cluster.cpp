#include "pomona/cluster.h"

#include <algorithm>
#include <map>
#include <sstream>

#include "pipeline/assoc/capture_cluster.h"
#include "pomona/ply.h"

namespace pomona {

Eigen::Vector3f Fruitlet::Centroid() const {
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (const auto& p : points) c += p;
  return points.empty() ? c : Eigen::Vector3f(c / static_cast<float>(points.size()));
}

size_t ClusterCloud::WithCloud() const {
  return static_cast<size_t>(std::count_if(fruitlets.begin(), fruitlets.end(), [](const Fruitlet& f) { return !f.points.empty(); }));
}

Result<ClusterCloud> LoadClusterCloud(const std::string& path) {
  POMONA_ASSIGN(PlyCloud ply, ReadPly(path));
  return ClusterFromPly(ply, path);
}

ClusterCloud ClusterFromPly(const PlyCloud& ply, const std::string& path) {
  ClusterCloud c;
  c.source = path;
  std::map<int, Fruitlet> byid;
  for (const auto& line : ply.comments) {
    std::istringstream in(line);
    std::string tag, key;
    in >> tag >> key;
    if (tag != "pomona") continue;
    if (key == "offset") {
      in >> c.offset.x() >> c.offset.y() >> c.offset.z();
    } else if (key == "tag_id") {
      std::string v;
      in >> v;
      c.tag_id = (v.empty() || v == "none") ? -1 : std::atoi(v.c_str());
    } else if (key == "detections") {
      std::string list;
      in >> list;
      std::stringstream ls(list);
      for (std::string item; std::getline(ls, item, ',');)
        if (!item.empty()) byid[std::atoi(item.c_str())].id = std::atoi(item.c_str());
    }
  }
  for (size_t i = 0; i < ply.points.size(); ++i) {
    auto& f = byid[ply.instance[i]];
    f.id = ply.instance[i];
    f.points.emplace_back(ply.points[i].x, ply.points[i].y, ply.points[i].z);
  }
  for (auto& [id, f] : byid) c.fruitlets.push_back(std::move(f));
  return c;
}

}  // namespace pomona
