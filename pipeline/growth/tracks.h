// From captures of many clusters over days to fruitlet tracks (one track = one physical
// fruitlet followed over dates).
//
// Clusters are told apart by their AprilTag: the tag found in the capture at extraction; when
// none was found, the capture.json tag_id, and failing that its cluster_id (each fallback is
// reported in `notes`). Per cluster and date the capture with the most fruitlet clouds is the
// primary shot; other shots of the same date are the secondary shots.
//
// Links (the pairs the associator runs, A earlier or the primary):
//   - primary(d) -> primary(d+1) for consecutive dates: the chain;
//   - primary(d) -> primary(d+2): bridges a fruitlet missed on date d+1 (used only to join a
//     track that ends at d to one that starts at d+2);
//   - primary(d) -> each secondary shot of d: extra measurements of the same date.
// Tracks start at every primary detection with a cloud that no earlier link continues.
#pragma once
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/assoc/association.h"
#include "pomona/cluster.h"
#include "runtime/result.h"

namespace pomona {

struct GrowthCapture {
  std::string name;                   // capture folder name
  std::string cluster_id;             // capture.json
  std::optional<int> json_tag_id;     // capture.json
  std::string date;                   // YYYY-MM-DD
  const ClusterCloud* cloud = nullptr;  // its fruitlets; tag_id as detected (-1: none)
};

enum class TagSource { kDetected, kCaptureJson, kClusterId };
const char* ToString(TagSource s);  // detected | capture.json | cluster_id

// The tag that names a capture's cluster: the detected one, else capture.json's tag_id, else
// none (-1: the capture goes by its cluster_id), with where it came from.
struct ClusterTag {
  int tag = -1;
  TagSource source = TagSource::kDetected;
};
ClusterTag ClusterTagOf(int detected, std::optional<int> json_tag_id);

struct ClusterSeries {
  std::string cluster;                      // cluster_id of its first capture
  int tag_id = -1;                          // -1: no tag (grouped by cluster_id)
  TagSource source = TagSource::kDetected;  // how its captures were grouped (weakest of them)
  std::vector<std::string> dates;           // sorted, unique
  std::vector<std::vector<size_t>> shots;   // per date: capture indices, the primary first
};

// Groups the captures into clusters (sorted by tag id, then cluster id). Fails on a bad date.
Result<std::vector<ClusterSeries>> GroupClusters(const std::vector<GrowthCapture>& captures,
                                                 std::vector<std::string>* notes);

enum class LinkKind { kNext, kSkip, kSameDate };
struct Link {
  size_t a = 0, b = 0;  // capture indices
  int date_a = 0, date_b = 0;
  LinkKind kind = LinkKind::kNext;
};
std::vector<Link> PlanLinks(const ClusterSeries& series);

struct TrackPoint {
  int date = 0;        // index into ClusterSeries::dates
  size_t capture = 0;  // capture index
  int detection = -1;  // mask / instance id
  bool primary = true;
};
struct Track {
  std::vector<TrackPoint> points;  // by date, the primary shot first within a date
};

// links[i] was associated into associations[i].
std::vector<Track> BuildTracks(const ClusterSeries& series, const std::vector<GrowthCapture>& captures,
                               const std::vector<Link>& links, const std::vector<Association>& associations);

}  // namespace pomona
