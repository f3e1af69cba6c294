#include "pipeline/capture/file_util.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

namespace pomona {

namespace {

// The whole file in one read into the bytes `place(size)` returns (a buffer of `size` bytes).
template <typename Place>
Result<size_t> ReadWhole(const std::string& path, Place&& place) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Fail(path + ": cannot open (missing file?)");
  bool ok = std::fseek(f, 0, SEEK_END) == 0;
  const long size = ok ? std::ftell(f) : -1;
  ok = size >= 0 && std::fseek(f, 0, SEEK_SET) == 0;
  ok = ok && std::fread(place(size_t(size)), 1, size_t(size), f) == size_t(size);
  std::fclose(f);
  if (!ok) return Fail(path + ": cannot read");
  return size_t(size);
}

}  // namespace

// One read into a string sized from the file (a capture's PFM is ~6 MB: a stringstream copied it
// through its growing buffer several times, ~5 % of extract-dataset's time).
Result<std::string> ReadTextFile(const std::string& path) {
  std::string bytes;
  POMONA_TRY(ReadWhole(path, [&](size_t n) { bytes.resize(n); return bytes.data(); }));
  return bytes;
}

Result<std::string_view> ReadFileReused(const std::string& path) {
  thread_local std::unique_ptr<char[]> buffer;
  thread_local size_t capacity = 0;
  POMONA_ASSIGN(const size_t size, ReadWhole(path, [&](size_t n) {
    if (n > capacity) buffer.reset(new char[n]), capacity = n;  // uninitialised: the read fills it
    return buffer.get();
  }));
  return std::string_view(buffer.get(), size);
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
