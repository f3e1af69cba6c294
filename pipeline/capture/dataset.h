// A dataset: a folder of capture folders plus pairs.json, a list of
// {a, b, day_gap, split}: two captures of one cluster on different days, a the earlier,
// split train|val|test (assigned per cluster, 60/20/20).
#pragma once
#include <string>
#include <vector>

#include "pomona/capture.h"
#include "runtime/result.h"

namespace pomona {

struct Pair {
  std::string a, b;  // capture folder names, a earlier
  int day_gap = 0;
  std::string split;  // "train" | "val" | "test"
};

struct Dataset {
  std::string dir;
  std::vector<std::string> captures;  // folder names holding a capture.json, sorted
  std::vector<Pair> pairs;

  // Lists the captures and reads pairs.json; a pair naming a missing capture, a bad split or
  // a non-positive day gap is an error naming pairs.json and the entry.
  static Result<Dataset> Load(const std::string& dir);
  Result<Capture> LoadCapture(const std::string& name, bool load_images = true) const;
  Result<Capture> LoadCapture(const std::string& name, const CaptureFiles& files) const;
  std::vector<Pair> PairsOfSplit(const std::string& split) const;
};

Result<std::vector<Pair>> ReadPairs(const std::string& path);
Status WritePairs(const std::string& path, const std::vector<Pair>& pairs);

}  // namespace pomona
