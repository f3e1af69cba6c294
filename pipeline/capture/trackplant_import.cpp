#include "pipeline/capture/trackplant_import.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <regex>
#include <set>

#include "pipeline/capture/dataset.h"
#include "pipeline/capture/file_util.h"

namespace fs = std::filesystem;

namespace pomona {
namespace {

struct Scan {
  fs::path path;
  std::string plant, species;
  int day = 0;
};

Result<PlyCloud> ReadScan(const fs::path& path) {
  POMONA_ASSIGN(std::string text, ReadTextFile(path.string()));
  PlyCloud cloud;
  const char* p = text.c_str();
  const char* end = p + text.size();
  int line = 0;
  while (p < end) {
    ++line;
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
    if (p < end && *p == '\n') {
      ++p;
      continue;
    }
    if (p >= end) break;
    char* q = nullptr;
    float v[3];
    for (float& x : v) {
      x = std::strtof(p, &q);
      if (q == p) return Fail(path.string() + ": line " + std::to_string(line) + " is not 'x y z label'");
      p = q;
    }
    long label = std::strtol(p, &q, 10);
    if (q == p) return Fail(path.string() + ": line " + std::to_string(line) + " has no integer label");
    p = q;
    while (p < end && *p != '\n') {
      if (*p != ' ' && *p != '\t' && *p != '\r') return Fail(path.string() + ": line " + std::to_string(line) + " has extra fields");
      ++p;
    }
    cloud.points.push_back({v[0], v[1], v[2]});
    cloud.instance.push_back(static_cast<int>(label));
  }
  if (cloud.points.empty()) return Fail(path.string() + ": no points");
  return cloud;
}

}  // namespace

Result<TrackPlantImportSummary> ImportTrackPlant(const std::string& src, const std::string& out_dir) {
  if (!fs::is_directory(src)) return Fail(src + ": TrackPlant3D folder does not exist");
  const std::regex name_re(R"(^(\d+)_(.+)_D(\d+)\.txt$)");
  std::vector<Scan> scans;
  for (const auto& e : fs::recursive_directory_iterator(src)) {
    if (!e.is_regular_file()) continue;
    std::smatch m;
    const std::string fname = e.path().filename().string();
    if (!std::regex_match(fname, m, name_re)) continue;
    Scan s;
    s.path = e.path();
    s.plant = m[2];
    // Dates count from 2020-01-01, a leap year: day indices 0..365 stay in it.
    if (m[3].length() > 9 || std::stoi(m[3]) > 365)
      return Fail(e.path().string() + ": day index D" + m[3].str() + " is out of range (0..365)");
    s.day = std::stoi(m[3]);
    s.species = s.plant.substr(0, s.plant.find_first_of("_0123456789"));
    scans.push_back(s);
  }
  if (scans.empty()) return Fail(src + ": no TrackPlant3D scans (<n>_<plant>_D<dd>.txt) found");
  std::sort(scans.begin(), scans.end(), [](const Scan& a, const Scan& b) { return std::tie(a.plant, a.day) < std::tie(b.plant, b.day); });

  // Split by plant within each species, in name order: test and val get at least one plant
  // each once a species has three.
  std::map<std::string, std::vector<std::string>> plants_by_species;
  for (const auto& s : scans) {
    auto& v = plants_by_species[s.species];
    if (v.empty() || v.back() != s.plant) v.push_back(s.plant);
  }
  std::map<std::string, std::string> split;
  int plants = 0;
  for (const auto& [sp, v] : plants_by_species) {
    const int n = static_cast<int>(v.size());
    int n_val = static_cast<int>(std::lround(0.2 * n)), n_test = static_cast<int>(std::lround(0.2 * n));
    if (n >= 3) n_val = std::max(1, n_val), n_test = std::max(1, n_test);
    for (int i = 0; i < n; ++i) split[v[i]] = i < n - n_val - n_test ? "train" : i < n - n_test ? "val" : "test";
    plants += n;
  }

  fs::path target = fs::path(out_dir);
  if (target.filename().empty()) target = target.parent_path();
  const std::string tmp = TempSibling(target.string());
  std::error_code ec;
  fs::create_directories(tmp, ec);
  if (ec) return Fail(tmp + ": cannot create folder: " + ec.message());
  auto work = [&]() -> Result<TrackPlantImportSummary> {
    std::vector<Pair> pairs;
    std::vector<std::pair<std::string, int>> done;  // capture name, day (same plant, in order)
    std::string current;
    for (const auto& s : scans) {
      if (s.plant != current) done.clear(), current = s.plant;
      POMONA_ASSIGN(PlyCloud cloud, ReadScan(s.path));
      // Centimetres in the source; metres here, centred on the scan's mean as the stereo
      // extraction centres each image, so scans and fruitlet clouds share units and frame.
      double mean[3] = {0, 0, 0};
      for (const auto& q : cloud.points) mean[0] += q.x, mean[1] += q.y, mean[2] += q.z;
      for (double& m : mean) m /= std::max<size_t>(1, cloud.points.size());
      for (auto& q : cloud.points)
        q = {static_cast<float>((q.x - mean[0]) * 0.01), static_cast<float>((q.y - mean[1]) * 0.01),
             static_cast<float>((q.z - mean[2]) * 0.01)};
      char offset[96];
      std::snprintf(offset, sizeof offset, "offset_m %.6f %.6f %.6f", mean[0] * 0.01, mean[1] * 0.01, mean[2] * 0.01);
      cloud.comments = {"TrackPlant3D scan " + s.path.filename().string(),
                        "metres (source centimetres x 0.01), centred: source = (point + offset_m) x 100", offset};
      char day[8];
      std::snprintf(day, sizeof day, "D%02d", s.day);
      Capture c;
      c.name = s.plant + "_" + day;
      c.cluster_id = s.plant;
      c.camera_info_file = "";
      c.source = CaptureSource::kReal;
      // Day indices, not dates, in the source: count from a fixed origin.
      int y = 2020, mo = 1, d = 1 + s.day;
      static const int mdays[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
      while (d > mdays[mo - 1]) d -= mdays[mo - 1], ++mo;
      char date[16];
      std::snprintf(date, sizeof date, "%04d-%02d-%02d", y, mo, d);
      c.date = date;
      Labels labels;
      for (int id : std::set<int>(cloud.instance.begin(), cloud.instance.end())) labels.detection_fruitlet[id] = id;
      c.labels = labels;
      c.clouds = std::move(cloud);
      POMONA_TRY(c.Save((fs::path(tmp) / c.name).string()));
      for (const auto& [prev, pday] : done)
        if (s.day > pday) pairs.push_back({prev, c.name, s.day - pday, split[s.plant]});
      done.push_back({c.name, s.day});
    }
    POMONA_TRY(WritePairs((fs::path(tmp) / "pairs.json").string(), pairs));
    if (fs::exists(target)) fs::remove_all(target, ec);
    fs::rename(tmp, target, ec);
    if (ec) return Fail(target.string() + ": cannot rename the finished dataset into place: " + ec.message());
    return TrackPlantImportSummary{plants, static_cast<int>(scans.size()), static_cast<int>(pairs.size())};
  };
  auto r = work();
  if (!r.ok()) fs::remove_all(tmp, ec);
  return r;
}

}  // namespace pomona
