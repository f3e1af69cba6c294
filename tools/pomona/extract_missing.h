// Extraction of a dataset's missing fruitlet clouds into DATASET/clouds/, with the progress
// bar: `extract-dataset` runs it over every capture, `batch` and `eval` over the captures of
// their pairs, so a synthetic or recorded dataset goes straight into them.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "pipeline/capture/dataset.h"
#include "runtime/context.h"

namespace pomona::cli {

// Image captures among `names` without DATASET/clouds/<name>.ply (all of them with force).
std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<std::string>& names, bool force);
// The captures of `pairs` without extracted clouds, extracted (`cmd` names the command in the
// line that says so). Returns the error line, "" when done.
std::string ExtractMissingForPairs(const Dataset& ds, const std::vector<Pair>& pairs, std::shared_ptr<Context>& ctx,
                                   const char* cmd);
// Extracts `todo`, `batch` captures per device submission, on ctx (made here when null).
// Returns the error line, "" when done.
std::string ExtractClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                          size_t batch = 8);

}  // namespace pomona::cli
