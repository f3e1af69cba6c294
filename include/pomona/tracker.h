// Tracker: live fruitlet tracking over a season, for a robot's own process. Each capture as it
// comes in (a folder, a Capture in memory, or its clouds) is extracted (stereo, refinement,
// clouds, AprilTag), put in its cluster by tag, associated with the cluster's track so far,
// given persistent fruitlet ids and diameters, and written to the season store (SQLite) in one
// transaction. The store alone carries the season: a new Tracker on the same file continues
// where the last one stopped. TrackResult says what happened to each mask.
//
//   auto tracker = pomona::Tracker::Open("season.db").value();
//   auto r = tracker->AddCaptureFolder("/data/captures/c0007_2026-05-21_0");  // or AddCapture(capture)
//   for (const auto& f : r->fruitlets) ... f.mask, f.fruitlet, f.number, f.diameter_mm
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pomona/associator_options.h"
#include "pomona/capture.h"
#include "pomona/cluster.h"
#include "pomona/context.h"
#include "pomona/season.h"
#include "pomona/stage_time.h"
#include "pomona/status.h"

namespace pomona {

struct TrackerOptions {
  AssociatorOptions method;       // the pairwise associator (default: the shipped transformer)
  int history = 9;                // captures of the cluster's track matched against; 1 = chained pairwise
  double min_score = 0;           // summed votes an id needs to be kept (else the fruitlet is new)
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
  // ctx: the process's device context (null: made here, as OpenContext picks it).
  static Result<std::unique_ptr<Tracker>> Open(const std::string& store_path, const TrackerOptions& options = {},
                                               std::shared_ptr<Context> ctx = nullptr);
  ~Tracker();
  // A capture in memory (images loaded), e.g. straight from the robot's cameras.
  Result<TrackResult> AddCapture(const Capture& capture);
  // A capture folder; one already in the store is not even read past capture.json.
  Result<TrackResult> AddCaptureFolder(const std::string& dir);
  // A capture whose fruitlet clouds are already extracted (e.g. DATASET/clouds/<name>.ply).
  Result<TrackResult> AddClouds(const CaptureInfo& info, const ClusterCloud& clouds, std::vector<StageTime> latency = {});

  // Every observation of a capture (by name), or of a persistent fruitlet, by date.
  Result<std::vector<StoredObservation>> CaptureObservations(const std::string& capture);
  Result<std::vector<StoredObservation>> FruitletObservations(int64_t fruitlet);

  const std::string& method() const;  // the associator's name
  const std::string& model() const;   // its model (or parameters) file's name

 private:
  struct Impl;  // the store, the extractor and the associator (tracker.cpp)
  Tracker();
  std::unique_ptr<Impl> impl_;
};

// JSON line of one capture: capture, cluster, date, per-mask persistent id and score, latency.
std::string TrackResultJson(const TrackResult& r);

}  // namespace pomona
