#include "pipeline/matcher/model_path.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>

namespace pomona {

namespace fs = std::filesystem;

Result<std::string> ResolveModelPath(const std::string& model, const std::string& ablation, bool scans) {
  if (!model.empty()) return model;
  if (const char* env = std::getenv("POMONA_MODEL"); env && *env && ablation.empty()) return std::string(env);
  const std::string file = !ablation.empty() ? "pomona_assoc_" + ablation + ".safetensors"
                           : scans          ? std::string("pomona_plants.safetensors")
                                            : std::string("pomona_assoc.safetensors");
  std::vector<fs::path> tried;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) tried.push_back(exe.parent_path().parent_path() / "share" / "pomona" / "models" / file);
#ifdef POMONA_SOURCE_MODELS
  tried.push_back(fs::path(POMONA_SOURCE_MODELS) / file);
#endif
  for (const auto& p : tried)
    if (fs::exists(p)) return p.string();
  std::string where;
  for (const auto& p : tried) where += (where.empty() ? "" : ", ") + p.string();
  return Fail("no association model '" + file + "' found (looked in " + where + "); pass --model or set POMONA_MODEL");
}

}  // namespace pomona
