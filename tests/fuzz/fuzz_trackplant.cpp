// Feeds the input as one TrackPlant3D text scan ("x y z label" per line) to ImportTrackPlant,
// which reads it and writes a scan-capture dataset into a per-process scratch folder.
// If the input starts with a line "name=<file name>", that names the scan file (so the
// "<n>_<plant>_D<dd>.txt" name parsing is fuzzed too) and the rest is the scan; otherwise the
// whole input is the scan, named 1_maize_plant1_D03.txt.
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <string>

#include "pipeline/capture/trackplant_import.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

// A file name the scratch folder can hold: 1..100 characters of [A-Za-z0-9_.-], not "." or "..".
bool SafeName(const std::string& n) {
  if (n.empty() || n.size() > 100 || n == "." || n == "..") return false;
  for (unsigned char ch : n)
    if (!std::isalnum(ch) && ch != '_' && ch != '.' && ch != '-') return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pomona_fuzz::ScratchDir scratch("trackplant");
  static const std::string src = scratch / "src", out = scratch / "out";
  std::string text(reinterpret_cast<const char*>(data), size), name = "1_maize_plant1_D03.txt";
  if (text.rfind("name=", 0) == 0) {
    const size_t nl = text.find('\n');
    const std::string n = text.substr(5, nl == std::string::npos ? std::string::npos : nl - 5);
    if (!SafeName(n)) return 0;
    name = n;
    text = nl == std::string::npos ? "" : text.substr(nl + 1);
  }
  static std::string previous;  // the folder holds exactly this input's scan
  if (previous.empty()) std::filesystem::create_directories(src);
  if (!previous.empty() && previous != name) std::filesystem::remove(src + "/" + previous);
  previous = name;
  pomona_fuzz::WriteFile(src + "/" + name, text.data(), text.size());
  (void)pomona::ImportTrackPlant(src, out);
  return 0;
}
