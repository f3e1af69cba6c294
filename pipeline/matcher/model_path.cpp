#include "pipeline/matcher/model_path.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

namespace pomona {

namespace fs = std::filesystem;

std::vector<std::string> ModelSearchDirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("POMONA_MODELS"); env && *env) dirs.push_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path bin = exe.parent_path();
    dirs.push_back((bin / "share" / "pomona" / "models").string());
    dirs.push_back((bin.parent_path() / "share" / "pomona" / "models").string());
  }
  // Beside the library itself, for a process that is not Pomona's (the Python module in
  // python3, a robot's own binary): PREFIX/lib[/<multiarch>]/libpomona_core.so finds
  // PREFIX/share/pomona/models.
  Dl_info info{};
  if (dladdr(reinterpret_cast<const void*>(&ModelSearchDirs), &info) && info.dli_fname) {
    const fs::path lib = fs::weakly_canonical(fs::path(info.dli_fname), ec).parent_path();  // no ".." of an rpath
    for (fs::path up = lib; !up.empty() && up != up.root_path(); up = up.parent_path()) {
      const std::string d = (up / "share" / "pomona" / "models").string();
      if (std::find(dirs.begin(), dirs.end(), d) == dirs.end()) dirs.push_back(d);
      if (up == lib.parent_path().parent_path()) break;  // the library's folder and two above
    }
  }
  return dirs;
}

Result<std::string> FindModelFile(const std::string& file) {
  const auto dirs = ModelSearchDirs();
  std::string where;
  for (const auto& d : dirs) {
    const fs::path p = fs::path(d) / file;
    if (fs::exists(p)) return p.string();
    where += (where.empty() ? "" : ", ") + d;
  }
  return Fail("no model file '" + file + "' found (looked in " + (where.empty() ? std::string("no folder") : where) +
              "); pass --model or set POMONA_MODEL (a file) or POMONA_MODELS (a folder)");
}

Result<std::string> ResolveModelPath(const std::string& model, const std::string& ablation, bool scans) {
  if (!model.empty()) return model;
  if (const char* env = std::getenv("POMONA_MODEL"); env && *env && ablation.empty()) return std::string(env);
  const std::string file = !ablation.empty() ? "pomona_assoc_" + ablation + ".safetensors"
                           : scans          ? std::string("pomona_plants.safetensors")
                                            : std::string("pomona_assoc.safetensors");
  return FindModelFile(file);
}

}  // namespace pomona
