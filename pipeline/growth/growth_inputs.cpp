#include "pipeline/growth/growth_inputs.h"

#include <algorithm>
#include <filesystem>

namespace fs = std::filesystem;

namespace pomona {

std::vector<std::string> ExpandCaptureFolders(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (const auto& a : args) {
    if (fs::exists(fs::path(a) / "capture.json") || !fs::is_directory(a)) {
      out.push_back(a);
      continue;
    }
    std::vector<std::string> inside;
    for (const auto& e : fs::directory_iterator(a))
      if (e.is_directory() && fs::exists(e.path() / "capture.json")) inside.push_back(e.path().string());
    std::sort(inside.begin(), inside.end());
    if (inside.empty()) out.push_back(a);  // Capture::Load reports it
    out.insert(out.end(), inside.begin(), inside.end());
  }
  return out;
}

std::string CachedCapturePly(const std::string& dir) {
  const fs::path p = fs::path(dir).lexically_normal();
  const fs::path name = p.filename().empty() ? p.parent_path().filename() : p.filename();
  const fs::path parent = p.filename().empty() ? p.parent_path().parent_path() : p.parent_path();
  const fs::path c = parent / "clouds" / (name.string() + ".ply");
  return fs::exists(c) ? c.string() : "";
}

}  // namespace pomona
