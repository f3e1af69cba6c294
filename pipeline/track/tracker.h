// Live fruitlet tracking over a season, for a robot's own process: each capture as it comes in
// is extracted (stereo, refinement, clouds, AprilTag), put in its cluster by tag, associated
// with the cluster's track so far (track_association.h), given persistent fruitlet ids and
// diameters, and written to the season store (store.h) in one transaction. The store alone
// carries the season: a new Tracker on the same file continues where the last one stopped.
//
//   auto tracker = pomona::Tracker::Open("season.db").value();
//   auto r = tracker->AddCaptureFolder("/data/captures/c0007_2026-05-21_0");  // or AddCapture(capture)
//   for (const auto& f : r->fruitlets) ... f.mask, f.fruitlet, f.number, f.diameter_mm
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/assoc/associator.h"
#include "pipeline/capture/capture.h"
#include "pipeline/clouds/capture_clouds.h"
#include "pipeline/growth/diameter.h"
#include "pipeline/methods/methods.h"
#include "pipeline/track/store.h"
#include "runtime/context.h"

namespace pomona {

struct TrackerOptions {
  AssociatorOptions method;       // the pairwise associator (default: the shipped transformer)
  int history = 3;                // captures of the cluster's track matched against; 1 = chained pairwise
  double min_score = 0;           // summed votes an id needs (track_association.h)
  DiameterOptions diameter;
  CaptureCloudOptions extract;
  // Open runs one synthetic capture (the orchard generator's, at the hand-held rig's 1440x1080)
  // through extraction and the matcher, untimed and not stored, so that the first capture of
  // the process finds the stereo matcher's buffers, the device ops and the heap warm.
  bool warm_up = true;
};

struct TrackedFruitlet {
  int mask = -1;
  int64_t fruitlet = 0;   // persistent id (0: the mask gave no cloud)
  int number = 0;         // within the cluster, 1-based (0: none)
  bool is_new = false;    // first seen in this capture
  float score = 0;        // summed association score for the id (0 when new)
  std::optional<double> diameter_mm;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // camera frame, metres
};

struct TrackResult {
  std::string capture;
  int64_t capture_id = 0;
  StoredCluster cluster;
  std::string date;
  bool already = false;               // in the store before: nothing was changed
  int history = 0;                    // captures it was matched against
  std::vector<TrackedFruitlet> fruitlets;  // every mask, by mask id
  std::vector<StageTime> latency;     // per stage, ms (extraction stages, history, associate, diameter, store)
  double total_ms = 0;
};

// What a capture says about itself (capture.json), for captures whose clouds are already made.
struct CaptureInfo {
  std::string name, cluster_id, date;
  std::optional<int> json_tag_id;
};

class Tracker {
 public:
  // ctx: the process's device context (null: made here, as Context::Create picks it).
  static Result<std::unique_ptr<Tracker>> Open(const std::string& store_path, const TrackerOptions& options = {},
                                               std::shared_ptr<Context> ctx = nullptr);
  // A capture in memory (images loaded), e.g. straight from the robot's cameras.
  Result<TrackResult> AddCapture(const Capture& capture);
  // A capture folder; one already in the store is not even read past capture.json.
  Result<TrackResult> AddCaptureFolder(const std::string& dir);
  // A capture whose fruitlet clouds are already extracted (e.g. DATASET/clouds/<name>.ply).
  Result<TrackResult> AddClouds(const CaptureInfo& info, const ClusterCloud& clouds, std::vector<StageTime> latency = {});

  // Every observation of a capture (by name), or of a persistent fruitlet, by date.
  Result<std::vector<StoredObservation>> CaptureObservations(const std::string& capture);
  Result<std::vector<StoredObservation>> FruitletObservations(int64_t fruitlet);

  SeasonStore& store() { return *store_; }
  const std::string& method() const { return method_; }
  const std::string& model() const { return model_; }

 private:
  Tracker() = default;
  Result<TrackResult> Existing(const StoredCapture& c);
  Status WarmUp();
  TrackerOptions opt_;
  std::shared_ptr<Context> ctx_;
  std::unique_ptr<SeasonStore> store_;
  std::unique_ptr<Associator> associator_;
  std::unique_ptr<CaptureExtractor> extractor_;  // made at Open, kept for the season
  std::string method_, model_;
};

// JSON line of one capture: capture, cluster, date, per-mask persistent id and score, latency.
std::string TrackResultJson(const TrackResult& r);

}  // namespace pomona
