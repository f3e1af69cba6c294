// The results file of `pomona batch` (one JSON line per pair, appended whole): held under an
// exclusive lock for the run, each batch's lines in one write() and fsync, so a killed run or a
// full disk keeps every finished line; FinishedPairs reads an earlier run's lines back for
// --resume, dropping a torn last line.
#pragma once
#include <set>
#include <string>

#include "runtime/result.h"

namespace pomona {

// The key of pair (a, b) in FinishedPairs' set.
std::string PairKey(const std::string& a, const std::string& b);

// The pairs (PairKey) of an earlier run's finished lines; truncates a torn last line. A line
// that is not a result line refuses (naming the file and the line).
Result<std::set<std::string>> FinishedPairs(const std::string& path);

// The results file, held under an exclusive lock for the whole run so that a second batch on
// the same file refuses instead of interleaving lines. A file this run created is removed if
// the run ends with nothing written to it, so a failed first pair leaves nothing behind.
// "-" is stdout (no lock, no fsync).
class ResultsFile {
 public:
  ~ResultsFile() { Close(); }
  Status Open(const std::string& path, bool creating);
  // Whole lines, in one write(), then fsync.
  Status Append(const std::string& lines);
  // Ends the run early: keeps every finished line, drops the file if it holds none of ours.
  void Abandon();
  void Close();

 private:
  std::string path_;
  int fd_ = -1;
  bool created_ = false, wrote_ = false, stdout_ = false;
};

}  // namespace pomona
