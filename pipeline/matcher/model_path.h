// Where the shipped models are found, at run time: $POMONA_MODELS (a folder), else
// share/pomona/models beside the running binary's folder (an installed prefix's bin/, the build
// tree, whose share/pomona/models links to the source tree's models/, or a gpu-check pack) or
// one level above it (bin/../share, build/tests/../share). Nothing is compiled in.
// The association model is an explicit --model, else $POMONA_MODEL, else pomona_assoc.safetensors
// there. Ablation models are named pomona_assoc_<ablation>.safetensors beside the main one;
// scans (laser-scanned plants, not fruitlet stereo) default to the plant model
// pomona_plants.safetensors.
#pragma once
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

// The folders searched for model files, in order (existing or not).
std::vector<std::string> ModelSearchDirs();
// The first `file` in ModelSearchDirs(), or a one-line error naming every folder tried.
Result<std::string> FindModelFile(const std::string& file);
Result<std::string> ResolveModelPath(const std::string& model, const std::string& ablation, bool scans = false);

}  // namespace pomona
