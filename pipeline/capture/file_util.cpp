#include "pipeline/capture/file_util.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

namespace pomona {

// One read into a string sized from the file (a capture's PFM is ~6 MB: a stringstream copied it
// through its growing buffer several times, ~5 % of extract-dataset's time).
Result<std::string> ReadTextFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Fail(path + ": cannot open (missing file?)");
  std::string bytes;
  bool ok = std::fseek(f, 0, SEEK_END) == 0;
  const long size = ok ? std::ftell(f) : -1;
  ok = size >= 0 && std::fseek(f, 0, SEEK_SET) == 0;
  if (ok) {
    bytes.resize(static_cast<size_t>(size));
    ok = std::fread(bytes.data(), 1, bytes.size(), f) == bytes.size();
  }
  std::fclose(f);
  if (!ok) return Fail(path + ": cannot read");
  return bytes;
}

Result<std::string_view> ReadFileReused(const std::string& path) {
  thread_local std::unique_ptr<char[]> buffer;
  thread_local size_t capacity = 0;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Fail(path + ": cannot open (missing file?)");
  bool ok = std::fseek(f, 0, SEEK_END) == 0;
  const long size = ok ? std::ftell(f) : -1;
  ok = size >= 0 && std::fseek(f, 0, SEEK_SET) == 0;
  if (ok && size_t(size) > capacity) {
    buffer.reset(new char[size_t(size)]);  // uninitialised: the read fills it
    capacity = size_t(size);
  }
  ok = ok && std::fread(buffer.get(), 1, size_t(size), f) == size_t(size);
  std::fclose(f);
  if (!ok) return Fail(path + ": cannot read");
  return std::string_view(buffer.get(), size_t(size));
}

std::string TempSibling(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

Status WriteFileAtomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = TempSibling(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Fail(path + ": cannot create file");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) {
      std::remove(tmp.c_str());
      return Fail(path + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    return Fail(path + ": cannot rename temp file: " + ec.message());
  }
  return {};
}

}  // namespace pomona
