#include "pipeline/assoc/results_file.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

namespace pomona {

std::string PairKey(const std::string& a, const std::string& b) { return a + "\n" + b; }

Result<std::set<std::string>> FinishedPairs(const std::string& path) {
  std::set<std::string> done;
  std::ifstream f(path, std::ios::binary);
  if (!f) return done;
  std::string content((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  size_t good = 0, pos = 0;
  while (pos < content.size()) {
    const size_t nl = content.find('\n', pos);
    if (nl == std::string::npos) break;  // torn line: no newline yet
    try {
      auto j = nlohmann::json::parse(content.substr(pos, nl - pos));
      done.insert(PairKey(j.at("a"), j.at("b")));
    } catch (const std::exception&) {
      return Fail(path + ": line " + std::to_string(done.size() + 1) + " is not a result line; not resuming over it");
    }
    good = nl + 1;
    pos = nl + 1;
  }
  if (good != content.size()) std::filesystem::resize_file(path, good);
  return done;
}


Status ResultsFile::Open(const std::string& path, bool creating) {
  path_ = path, created_ = creating;
  if (path == "-") {  // stdout: no lock, no fsync (a pipe has neither)
    stdout_ = true, created_ = false, path_ = "stdout";
    fd_ = ::dup(STDOUT_FILENO);
    if (fd_ < 0) return Fail(std::string("stdout: cannot write: ") + std::strerror(errno));
    return {};
  }
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) return Fail(path + ": cannot open for writing: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_), fd_ = -1;
    return Fail(path + ": another pomona batch is writing it (wait for it, or give another --out)");
  }
  return {};
}

Status ResultsFile::Append(const std::string& lines) {
  const ssize_t n = ::write(fd_, lines.data(), lines.size());
  if (n != static_cast<ssize_t>(lines.size()))
    return Fail(path_ + ": write failed: " + (n < 0 ? std::strerror(errno) : "short write (disk full or file-size limit)"));
  if (!stdout_ && ::fsync(fd_) != 0) return Fail(path_ + ": write failed: " + std::strerror(errno));
  wrote_ = true;
  return {};
}

void ResultsFile::Abandon() {
  if (fd_ >= 0 && created_ && !wrote_) ::unlink(path_.c_str());
  Close();
}

void ResultsFile::Close() {
  if (fd_ >= 0) ::close(fd_), fd_ = -1;
}

}  // namespace pomona
