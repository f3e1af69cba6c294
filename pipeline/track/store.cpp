#include "pipeline/track/store.h"

#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <thread>

namespace pomona {
namespace {
constexpr int kBusyTimeoutMs = 600000;  // how long a process waits for another one's transaction

const char* kSchema = R"sql(
CREATE TABLE clusters(
  id INTEGER PRIMARY KEY, key TEXT NOT NULL UNIQUE, cluster_id TEXT NOT NULL, tag_id INTEGER,
  tag_source TEXT NOT NULL);
CREATE TABLE captures(
  id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, cluster INTEGER NOT NULL REFERENCES clusters(id),
  date TEXT NOT NULL, tag_id INTEGER, offset_x REAL NOT NULL, offset_y REAL NOT NULL, offset_z REAL NOT NULL);
CREATE INDEX captures_by_cluster ON captures(cluster, date);
CREATE TABLE fruitlets(
  id INTEGER PRIMARY KEY, cluster INTEGER NOT NULL REFERENCES clusters(id), number INTEGER NOT NULL,
  first_capture INTEGER NOT NULL REFERENCES captures(id), UNIQUE(cluster, number));
CREATE TABLE observations(
  capture INTEGER NOT NULL REFERENCES captures(id), mask INTEGER NOT NULL, fruitlet INTEGER REFERENCES fruitlets(id),
  cx REAL, cy REAL, cz REAL, diameter_mm REAL, score REAL NOT NULL, method TEXT NOT NULL, model TEXT NOT NULL,
  points BLOB, PRIMARY KEY(capture, mask));
CREATE INDEX observations_by_fruitlet ON observations(fruitlet);
)sql";

// A prepared statement, finalised on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) { rc_ = sqlite3_prepare_v2(db, sql, -1, &s_, nullptr); }
  ~Stmt() { sqlite3_finalize(s_); }
  bool ok() const { return rc_ == SQLITE_OK; }
  Stmt& Bind(int i, int64_t v) { return Check(sqlite3_bind_int64(s_, i, v)); }
  Stmt& Bind(int i, double v) { return Check(sqlite3_bind_double(s_, i, v)); }
  Stmt& Bind(int i, const std::string& v) { return Check(sqlite3_bind_text(s_, i, v.data(), int(v.size()), SQLITE_TRANSIENT)); }
  Stmt& BindNull(int i) { return Check(sqlite3_bind_null(s_, i)); }
  Stmt& BindBlob(int i, const void* p, size_t n) { return Check(sqlite3_bind_blob64(s_, i, p, n, SQLITE_TRANSIENT)); }
  // SQLITE_ROW: a row is there; SQLITE_DONE: finished; else an error (kept in rc()).
  int Step() {
    if (rc_ != SQLITE_OK && rc_ != SQLITE_ROW) return rc_;  // a failed prepare or bind
    rc_ = sqlite3_step(s_);
    if (rc_ != SQLITE_DONE) return rc_;
    rc_ = SQLITE_OK;
    return SQLITE_DONE;
  }
  int rc() const { return rc_; }
  int64_t Int(int c) const { return sqlite3_column_int64(s_, c); }
  double Real(int c) const { return sqlite3_column_double(s_, c); }
  bool Null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
  std::string Text(int c) const {
    const unsigned char* t = sqlite3_column_text(s_, c);
    return t ? std::string(reinterpret_cast<const char*>(t), size_t(sqlite3_column_bytes(s_, c))) : std::string();
  }
  std::string Blob(int c) const {
    const void* p = sqlite3_column_blob(s_, c);
    return p ? std::string(static_cast<const char*>(p), size_t(sqlite3_column_bytes(s_, c))) : std::string();
  }
  int Columns() const { return sqlite3_column_count(s_); }
  int Type(int c) const { return sqlite3_column_type(s_, c); }

 private:
  Stmt& Check(int rc) {
    if (rc != SQLITE_OK && rc_ == SQLITE_OK) rc_ = rc;
    return *this;
  }
  sqlite3_stmt* s_ = nullptr;
  int rc_;
};

std::string PackPoints(const std::vector<Eigen::Vector3f>& pts) {
  std::string b(pts.size() * 12, '\0');
  for (size_t i = 0; i < pts.size(); ++i) std::memcpy(&b[i * 12], pts[i].data(), 12);  // x86/ARM: little-endian
  return b;
}

Result<std::vector<Eigen::Vector3f>> UnpackPoints(const std::string& b) {
  if (b.size() % 12) return Fail("a cloud of " + std::to_string(b.size()) + " bytes (not x, y, z float32 points)");
  std::vector<Eigen::Vector3f> pts(b.size() / 12);
  for (size_t i = 0; i < pts.size(); ++i) std::memcpy(pts[i].data(), &b[i * 12], 12);
  return pts;
}

uint64_t Fnv1a(const std::string& s, uint64_t h) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

}  // namespace

std::string SeasonStore::Error(const std::string& what) const {
  return path_ + ": " + what + ": " + (db_ ? sqlite3_errmsg(db_) : "cannot open");
}

// SQLITE_BUSY that the busy handler did not wait out: two processes opening a new store at once
// race on switching it to WAL (an exclusive lock SQLite does not wait for), ~40 % of tries here
// with the CPUs loaded. Every statement Exec runs (pragmas, BEGIN IMMEDIATE, the schema under
// its write lock) can simply run again, so it does, for as long as the busy timeout allows.
Status SeasonStore::Exec(const std::string& sql) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(kBusyTimeoutMs);
  for (;;) {
    char* msg = nullptr;
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &msg);
    if (rc == SQLITE_OK) return {};
    std::string m = path_ + ": " + (msg ? msg : "SQLite error");
    sqlite3_free(msg);
    if ((rc & 0xff) != SQLITE_BUSY || std::chrono::steady_clock::now() > until) return Fail(m);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

Result<std::unique_ptr<SeasonStore>> SeasonStore::Open(const std::string& path) {
  std::unique_ptr<SeasonStore> s(new SeasonStore);
  s->path_ = path;
  if (sqlite3_open_v2(path.c_str(), &s->db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr) !=
      SQLITE_OK)
    return Fail(s->Error("cannot open the season store"));
  sqlite3_busy_timeout(s->db_, kBusyTimeoutMs);  // another process's capture takes well under a second
  sqlite3_extended_result_codes(s->db_, 1);
  // A file that is not SQLite fails here, on the first read.
  {
    Stmt q(s->db_, "PRAGMA user_version");
    if (!q.ok() || q.Step() != SQLITE_ROW) return Fail(path + ": not a season store (" + sqlite3_errmsg(s->db_) + ")");
  }
  if (path != ":memory:") {
    POMONA_TRY(s->Exec("PRAGMA journal_mode=WAL"));
  }
  POMONA_TRY(s->Exec("PRAGMA synchronous=FULL; PRAGMA foreign_keys=ON"));
  // Creating the schema is itself one transaction, so two processes creating one store agree.
  POMONA_ASSIGN(Transaction t, s->Begin());
  int version = 0;
  bool empty = true;
  {
    Stmt q(s->db_, "PRAGMA user_version");
    if (q.Step() != SQLITE_ROW) return Fail(s->Error("reading the schema version"));
    version = int(q.Int(0));
    Stmt n(s->db_, "SELECT count(*) FROM sqlite_master");
    if (n.Step() != SQLITE_ROW) return Fail(s->Error("reading the schema"));
    empty = n.Int(0) == 0;
  }
  if (version == 0 && empty) {
    POMONA_TRY(s->Exec(kSchema));
    POMONA_TRY(s->Exec("PRAGMA user_version=" + std::to_string(kSeasonStoreSchema)));
  } else if (version != kSeasonStoreSchema) {
    return Fail(path + ": season store schema version " + std::to_string(version) + ", this build reads " +
                std::to_string(kSeasonStoreSchema) + (version == 0 ? " (an SQLite file that is not a season store)" : ""));
  }
  POMONA_TRY(t.Commit());
  return s;
}

SeasonStore::~SeasonStore() {
  if (db_) sqlite3_close_v2(db_);
}

Result<SeasonStore::Transaction> SeasonStore::Begin() {
  POMONA_TRY(Exec("BEGIN IMMEDIATE"));
  return Transaction(this);
}

SeasonStore::Transaction::~Transaction() {
  if (store_) sqlite3_exec(store_->db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

Status SeasonStore::Transaction::Commit() {
  SeasonStore* s = store_;
  store_ = nullptr;
  if (!s) return Fail("transaction already finished");
  if (sqlite3_exec(s->db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
    const std::string e = s->Error("commit");
    sqlite3_exec(s->db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return Fail(e);
  }
  return {};
}

std::string SeasonStore::ClusterKey(int tag, const std::string& cluster_id) {
  return tag >= 0 ? "tag " + std::to_string(tag) : "cluster " + cluster_id;
}

namespace {

StoredCapture ReadCapture(const Stmt& q) {  // id, name, cluster, date, tag_id, offset x y z
  StoredCapture c;
  c.id = q.Int(0);
  c.name = q.Text(1);
  c.cluster = q.Int(2);
  c.date = q.Text(3);
  c.tag_id = q.Null(4) ? -1 : int(q.Int(4));
  c.offset = Eigen::Vector3f(float(q.Real(5)), float(q.Real(6)), float(q.Real(7)));
  return c;
}

constexpr const char* kCaptureCols = "c.id, c.name, c.cluster, c.date, c.tag_id, c.offset_x, c.offset_y, c.offset_z";

}  // namespace

Result<std::optional<StoredCapture>> SeasonStore::FindCapture(const std::string& name) {
  Stmt q(db_, (std::string("SELECT ") + kCaptureCols + " FROM captures c WHERE c.name = ?").c_str());
  q.Bind(1, name);
  const int rc = q.Step();
  if (rc == SQLITE_ROW) return std::optional<StoredCapture>(ReadCapture(q));
  if (rc != SQLITE_DONE) return Fail(Error("reading captures"));
  return std::optional<StoredCapture>();
}

Result<std::optional<StoredCluster>> SeasonStore::FindCluster(const std::string& key) {
  Stmt q(db_, "SELECT id, key, cluster_id, tag_id, tag_source FROM clusters WHERE key = ?");
  q.Bind(1, key);
  const int rc = q.Step();
  if (rc == SQLITE_ROW)
    return std::optional<StoredCluster>(
        StoredCluster{q.Int(0), q.Text(1), q.Text(2), q.Null(3) ? -1 : int(q.Int(3)), q.Text(4)});
  if (rc != SQLITE_DONE) return Fail(Error("reading clusters"));
  return std::optional<StoredCluster>();
}

Result<int64_t> SeasonStore::Add(NewCapture& c) {
  const std::string key = ClusterKey(c.cluster_tag, c.cluster_id);
  POMONA_ASSIGN(auto cl, FindCluster(key));
  int64_t cluster = 0;
  if (cl) {
    cluster = cl->id;
  } else {
    Stmt ins(db_, "INSERT INTO clusters(key, cluster_id, tag_id, tag_source) VALUES(?, ?, ?, ?)");
    ins.Bind(1, key).Bind(2, c.cluster_id).Bind(4, c.tag_source);
    if (c.cluster_tag >= 0) ins.Bind(3, int64_t{c.cluster_tag}); else ins.BindNull(3);
    if (ins.Step() != SQLITE_DONE) return Fail(Error("adding cluster " + key));
    cluster = sqlite3_last_insert_rowid(db_);
  }
  Stmt cap(db_, "INSERT INTO captures(name, cluster, date, tag_id, offset_x, offset_y, offset_z) VALUES(?, ?, ?, ?, ?, ?, ?)");
  cap.Bind(1, c.name).Bind(2, cluster).Bind(3, c.date);
  if (c.tag_id >= 0) cap.Bind(4, int64_t{c.tag_id}); else cap.BindNull(4);
  cap.Bind(5, double(c.offset.x())).Bind(6, double(c.offset.y())).Bind(7, double(c.offset.z()));
  if (cap.Step() != SQLITE_DONE) return Fail(Error("adding capture " + c.name));
  const int64_t capture = sqlite3_last_insert_rowid(db_);

  int64_t number = 0;
  {
    Stmt q(db_, "SELECT coalesce(max(number), 0) FROM fruitlets WHERE cluster = ?");
    q.Bind(1, cluster);
    if (q.Step() != SQLITE_ROW) return Fail(Error("reading fruitlets"));
    number = q.Int(0);
  }
  for (NewObservation& o : c.observations) {
    if (!o.new_fruitlet) continue;
    Stmt f(db_, "INSERT INTO fruitlets(cluster, number, first_capture) VALUES(?, ?, ?)");
    f.Bind(1, cluster).Bind(2, ++number).Bind(3, capture);
    if (f.Step() != SQLITE_DONE) return Fail(Error("adding a fruitlet"));
    o.fruitlet = sqlite3_last_insert_rowid(db_);
  }
  for (const NewObservation& o : c.observations) {
    Stmt ob(db_,
            "INSERT INTO observations(capture, mask, fruitlet, cx, cy, cz, diameter_mm, score, method, model, points) "
            "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    ob.Bind(1, capture).Bind(2, int64_t{o.mask});
    if (o.fruitlet > 0) ob.Bind(3, o.fruitlet); else ob.BindNull(3);
    if (o.points) {
      ob.Bind(4, double(o.centroid.x())).Bind(5, double(o.centroid.y())).Bind(6, double(o.centroid.z()));
      const std::string blob = PackPoints(*o.points);
      ob.BindBlob(11, blob.data(), blob.size());
    } else {
      ob.BindNull(4).BindNull(5).BindNull(6).BindNull(11);
    }
    if (o.diameter_mm) ob.Bind(7, *o.diameter_mm); else ob.BindNull(7);
    ob.Bind(8, double(o.score)).Bind(9, c.method).Bind(10, c.model);
    if (ob.Step() != SQLITE_DONE) return Fail(Error("adding mask " + std::to_string(o.mask) + " of " + c.name));
  }
  return capture;
}

Result<std::vector<StoredCluster>> SeasonStore::Clusters() {
  Stmt q(db_, "SELECT id, key, cluster_id, tag_id, tag_source FROM clusters ORDER BY id");
  std::vector<StoredCluster> out;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW)
    out.push_back({q.Int(0), q.Text(1), q.Text(2), q.Null(3) ? -1 : int(q.Int(3)), q.Text(4)});
  if (rc != SQLITE_DONE) return Fail(Error("reading clusters"));
  return out;
}

Result<std::vector<StoredCapture>> SeasonStore::Captures(int64_t cluster) {
  Stmt q(db_, (std::string("SELECT ") + kCaptureCols + " FROM captures c WHERE ? = 0 OR c.cluster = ? ORDER BY c.date, c.id").c_str());
  q.Bind(1, cluster).Bind(2, cluster);
  std::vector<StoredCapture> out;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out.push_back(ReadCapture(q));
  if (rc != SQLITE_DONE) return Fail(Error("reading captures"));
  return out;
}

Result<std::vector<StoredCapture>> SeasonStore::RecentCaptures(int64_t cluster, const std::string& before, int n) {
  Stmt q(db_, (std::string("SELECT ") + kCaptureCols +
               " FROM captures c WHERE c.cluster = ? AND (? = '' OR c.date <= ?) ORDER BY c.date DESC, c.id DESC LIMIT ?")
                  .c_str());
  q.Bind(1, cluster).Bind(2, before).Bind(3, before).Bind(4, int64_t{n});
  std::vector<StoredCapture> out;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out.push_back(ReadCapture(q));
  if (rc != SQLITE_DONE) return Fail(Error("reading captures"));
  return out;
}

namespace {

constexpr const char* kObsCols =
    "o.capture, o.mask, o.fruitlet, coalesce(f.number, 0), o.cx, o.cy, o.cz, o.diameter_mm, o.score, o.method, "
    "o.model, o.points";

Result<StoredObservation> ReadObservation(const Stmt& q, bool with_points, const std::string& path) {
  StoredObservation o;
  o.capture = q.Int(0);
  o.mask = int(q.Int(1));
  o.fruitlet = q.Null(2) ? 0 : q.Int(2);
  o.number = int(q.Int(3));
  if (!q.Null(4)) o.centroid = Eigen::Vector3f(float(q.Real(4)), float(q.Real(5)), float(q.Real(6)));
  if (!q.Null(7)) o.diameter_mm = q.Real(7);
  o.score = float(q.Real(8));
  o.method = q.Text(9);
  o.model = q.Text(10);
  if (with_points && !q.Null(11)) {
    auto p = UnpackPoints(q.Blob(11));
    if (!p.ok()) return Fail(path + ": capture " + std::to_string(o.capture) + " mask " + std::to_string(o.mask) + ": " + p.error());
    o.points = std::move(p).value();
  }
  return o;
}

}  // namespace

// Observations joined with their fruitlets, `tail` the rest of the query (joins, WHERE on ?, ORDER).
Result<std::vector<StoredObservation>> SeasonStore::QueryObservations(const std::string& tail, int64_t key,
                                                                     bool with_points) {
  Stmt q(db_, (std::string("SELECT ") + kObsCols + " FROM observations o " + tail).c_str());
  q.Bind(1, key);
  std::vector<StoredObservation> out;
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
    POMONA_ASSIGN(auto o, ReadObservation(q, with_points, path_));
    out.push_back(std::move(o));
  }
  if (rc != SQLITE_DONE) return Fail(Error("reading observations"));
  return out;
}

Result<std::vector<StoredObservation>> SeasonStore::Observations(int64_t capture, bool with_points) {
  return QueryObservations("LEFT JOIN fruitlets f ON f.id = o.fruitlet WHERE o.capture = ? ORDER BY o.mask", capture,
                           with_points);
}

Result<std::vector<StoredObservation>> SeasonStore::FruitletObservations(int64_t fruitlet, bool with_points) {
  return QueryObservations(
      "JOIN fruitlets f ON f.id = o.fruitlet JOIN captures c ON c.id = o.capture WHERE o.fruitlet = ? "
      "ORDER BY c.date, c.id",
      fruitlet, with_points);
}

Result<std::string> SeasonStore::Dump() {
  std::string out = "user_version " + std::to_string(kSeasonStoreSchema) + "\n";
  const std::pair<const char*, const char*> tables[] = {{"clusters", "id"},
                                                        {"captures", "id"},
                                                        {"fruitlets", "id"},
                                                        {"observations", "capture, mask"}};
  for (const auto& [table, key] : tables) {
    Stmt q(db_, (std::string("SELECT * FROM ") + table + " ORDER BY " + key).c_str());
    int rc;
    while ((rc = q.Step()) == SQLITE_ROW) {
      out += table;
      char buf[64];
      for (int c = 0; c < q.Columns(); ++c) {
        switch (q.Type(c)) {
          case SQLITE_NULL: out += " NULL"; break;
          case SQLITE_INTEGER: out.append(" ").append(std::to_string(q.Int(c))); break;
          case SQLITE_FLOAT: std::snprintf(buf, sizeof buf, " %.17g", q.Real(c)); out += buf; break;
          case SQLITE_TEXT: out.append(" '").append(q.Text(c)).append("'"); break;
          default: {
            const std::string b = q.Blob(c);
            std::snprintf(buf, sizeof buf, " blob:%zu:%016llx:%016llx", b.size(),
                          static_cast<unsigned long long>(Fnv1a(b, 14695981039346656037ull)),
                          static_cast<unsigned long long>(Fnv1a(b, 1469598103934665603ull ^ b.size())));
            out += buf;
          }
        }
      }
      out += "\n";
    }
    if (rc != SQLITE_DONE) return Fail(Error(std::string("reading ") + table));
  }
  return out;
}

}  // namespace pomona
