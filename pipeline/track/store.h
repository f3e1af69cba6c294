// The season store: one SQLite file holding what the tracker knows about a season, so that a
// robot can stop at any point and continue from the file alone (no capture folders needed).
//
//   clusters      one per AprilTag (or cluster_id when a cluster has no tag)
//   captures      one per capture folder name (UNIQUE: adding it again is a no-op), its date,
//                 detected tag and centring offset
//   fruitlets     persistent ids: id (global), number (1-based within the cluster), first capture
//   observations  per capture and mask: the persistent fruitlet (NULL: no cloud), camera-frame
//                 centroid, diameter, association score, method and model, and the fruitlet's
//                 centred cloud (float32 x, y, z, little-endian) from which later captures are
//                 matched against it
//
// Schema version in PRAGMA user_version. Every capture is one BEGIN IMMEDIATE transaction
// (WAL journal, synchronous=FULL): a process killed at any point leaves the store as it was
// before or after that capture; a second process waits (busy_timeout) instead of failing, and
// since the transaction covers reading the track too, the two are serialised.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pomona/season.h"
#include "runtime/result.h"

struct sqlite3;

namespace pomona {

constexpr int kSeasonStoreSchema = 1;

struct StoredCapture {
  int64_t id = 0;
  std::string name;
  int64_t cluster = 0;
  std::string date;
  int tag_id = -1;  // detected in this capture (-1: none)
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();
};

// One capture to add. An observation with new_fruitlet set gets a fresh persistent id.
struct NewObservation {
  int mask = -1;
  int64_t fruitlet = 0;  // existing persistent id, or 0
  bool new_fruitlet = false;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  std::optional<double> diameter_mm;
  float score = 0;
  const std::vector<Eigen::Vector3f>* points = nullptr;  // null: no cloud
};

struct NewCapture {
  std::string name, date, cluster_id, tag_source;
  int tag_id = -1;          // detected
  int cluster_tag = -1;     // the tag the cluster is keyed by (-1: by cluster_id)
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();
  std::string method, model;
  std::vector<NewObservation> observations;
};

class SeasonStore {
 public:
  // Opens (creating when absent) the store; ":memory:" for a store that lives in the process.
  // Fails on a file that is not a store or has another schema version.
  static Result<std::unique_ptr<SeasonStore>> Open(const std::string& path);
  ~SeasonStore();
  SeasonStore(const SeasonStore&) = delete;
  SeasonStore& operator=(const SeasonStore&) = delete;
  const std::string& path() const { return path_; }

  // The write transaction of one capture: Begin (BEGIN IMMEDIATE: waits for another writer),
  // reads, Add, Commit. Destroyed uncommitted, it rolls back.
  class Transaction {
   public:
    ~Transaction();
    Transaction(Transaction&& o) noexcept : store_(o.store_) { o.store_ = nullptr; }
    Transaction& operator=(Transaction&&) = delete;
    Status Commit();

   private:
    friend class SeasonStore;
    explicit Transaction(SeasonStore* s) : store_(s) {}
    SeasonStore* store_;
  };
  Result<Transaction> Begin();

  static std::string ClusterKey(int tag, const std::string& cluster_id);
  Result<std::optional<StoredCapture>> FindCapture(const std::string& name);
  Result<std::optional<StoredCluster>> FindCluster(const std::string& key);
  // Inside a transaction: the capture, its cluster (made when new), its new fruitlets and its
  // observations; fills the new fruitlets' ids into `c`. Returns the capture's id.
  Result<int64_t> Add(NewCapture& c);

  Result<std::vector<StoredCluster>> Clusters();
  // By date, then insertion; cluster 0: every capture.
  Result<std::vector<StoredCapture>> Captures(int64_t cluster = 0);
  // The cluster's last `n` captures before date `before` (inclusive; "" = any), newest first.
  Result<std::vector<StoredCapture>> RecentCaptures(int64_t cluster, const std::string& before, int n);
  // By mask; with_points loads the clouds.
  Result<std::vector<StoredObservation>> Observations(int64_t capture, bool with_points);
  // Every observation of a fruitlet, by date.
  Result<std::vector<StoredObservation>> FruitletObservations(int64_t fruitlet, bool with_points);

  // The whole content as text, rows in key order (clouds as length and hashes): two stores
  // with equal dumps hold the same season.
  Result<std::string> Dump();

 private:
  SeasonStore() = default;
  Status Exec(const std::string& sql);
  std::string Error(const std::string& what) const;
  Result<std::vector<StoredObservation>> QueryObservations(const std::string& tail, int64_t key, bool with_points);
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace pomona
