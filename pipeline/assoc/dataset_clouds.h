// Where a dataset's fruitlet clouds live: image captures have them extracted once into
// DATASET/clouds/<capture>.ply (by `pomona extract-dataset`, or by batch, eval and the Python
// module for the captures they need), scan captures carry <capture>/clouds.ply.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/assoc/cluster.h"
#include "pipeline/capture/dataset.h"
#include "pipeline/clouds/capture_clouds.h"

namespace pomona {

std::string ExtractedCloudPath(const Dataset& ds, const std::string& capture);
Result<ClusterCloud> LoadCaptureClouds(const Dataset& ds, const std::string& capture);

// Image captures among `names` without DATASET/clouds/<name>.ply (all image captures with force).
std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<std::string>& names, bool force);
// The captures of `pairs` that CapturesToExtract names.
std::vector<std::string> CapturesToExtract(const Dataset& ds, const std::vector<Pair>& pairs);
// Extracts `todo` into DATASET/clouds/ (each file written whole), `batch` captures per device
// submission, on ctx (made here when null; the batch's images load on every core);
// progress(done) after each batch; the stages' times summed into *times when given.
Status ExtractDatasetClouds(const Dataset& ds, const std::vector<std::string>& todo, std::shared_ptr<Context>& ctx,
                            size_t batch = 8, const std::function<void(size_t)>& progress = {},
                            ExtractTimes* times = nullptr, const CaptureCloudOptions& opt = {});
// Detection id -> fruitlet id from the capture's labels.json (empty when unlabelled).
Result<std::map<int, int>> LoadDetectionLabels(const Dataset& ds, const std::string& capture);

}  // namespace pomona
