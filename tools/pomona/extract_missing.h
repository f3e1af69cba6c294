// Extraction of a dataset's missing fruitlet clouds into DATASET/clouds/
// (pipeline/assoc/dataset_clouds.h), with the progress bar and the stage summary: `extract-dataset` runs it over every capture, `batch` and `eval` over the captures of
// their pairs, so a synthetic or recorded dataset goes straight into them.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "pipeline/assoc/dataset_clouds.h"
#include "runtime/context.h"

namespace pomona::cli {

// The captures of `pairs` without extracted clouds, extracted (`cmd` names the command in the
// line that says so). Returns the error line, "" when done.
std::string ExtractMissingForPairs(const Dataset& ds, const std::vector<Pair>& pairs, std::shared_ptr<Context>& ctx,
                                   const char* cmd);
// Extracts `todo`, `batch` captures per device submission, on ctx (made here when null), with
// the summary line on stderr (and, with json, its figures as one JSON line on stdout).
// Returns the error line, "" when done.
std::string ExtractClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                          size_t batch = 8, const CaptureCloudOptions& opt = {}, bool json = false);
// The summary line: the critical path (adds up to the wall time), the stages summed over the
// captures, and the CPU time against cores x wall.
std::string ExtractSummary(const DatasetExtractTimes& t, size_t captures);

}  // namespace pomona::cli
