// Where a dataset's fruitlet clouds live: image captures have them extracted once into
// DATASET/clouds/<capture>.ply (by `pomona extract-dataset`, or by batch, eval and the Python
// module for the captures they need), scan captures carry <capture>/clouds.ply.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pomona/cluster.h"
#include "pipeline/capture/dataset.h"
#include "pipeline/clouds/capture_clouds.h"

namespace pomona {

std::string ExtractedCloudPath(const Dataset& ds, const std::string& capture);
Result<ClusterCloud> LoadCaptureClouds(const Dataset& ds, const std::string& capture);

// Image captures among `names` without DATASET/clouds/<name>.ply (all image captures with force).
std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<std::string>& names, bool force);
// The captures of `pairs` that CapturesToExtract names.
std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<Pair>& pairs);
// Where a dataset extraction's time went. The critical path is the main thread's: waiting for
// a batch's captures to be read, the batch's host stages and device stages, waiting for the
// previous batch's files to be written; it adds up to the wall time. `stages` and read / write
// are each capture's stage times summed (threads overlap, so they add up to more than the
// wall); cpu_ms is the process's CPU time, and idle what the cores had left.
struct DatasetExtractTimes {
  ExtractTimes stages;
  double read_ms = 0, write_ms = 0;
  double wall_ms = 0, cpu_ms = 0;
  unsigned cores = 1;
  double wait_read_ms = 0, host_ms = 0, device_ms = 0, wait_write_ms = 0;
  double idle_ms() const { return std::max(0.0, cores * wall_ms - cpu_ms); }
};

// Extracts `todo` into DATASET/clouds/ (each file written whole), `batch` captures per device
// submission, on ctx (made here when null). Three stages overlap: the next batch's captures
// load (on every core) and the previous batch's files are written while a batch is extracted.
// progress(done) after each batch; where the time went into *times when given.
Status ExtractDatasetClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                            size_t batch = 8, const std::function<void(size_t)>& progress = {},
                            DatasetExtractTimes* times = nullptr, const CaptureCloudOptions& opt = {});
// Detection id -> fruitlet id from the capture's labels.json (empty when unlabelled).
Result<std::map<int, int>> LoadDetectionLabels(const Dataset& ds, const std::string& capture);

}  // namespace pomona
