// Helpers shared by the fuzz targets: the input as a file for readers that only take a path.
#pragma once
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace pomona_fuzz {

// One in-memory file (memfd) per process, rewritten for each input: no disk, no folder.
// path() is /proc/self/fd/N, which the readers open (and mmap) like any file.
class MemFile {
 public:
  MemFile() {
    fd_ = memfd_create("pomona-fuzz", 0);
    if (fd_ < 0) std::perror("memfd_create"), std::abort();
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  const std::string& Write(const uint8_t* data, size_t size) {
    if (ftruncate(fd_, 0) != 0 || (size && pwrite(fd_, data, size, 0) != static_cast<ssize_t>(size)))
      std::perror("memfd write"), std::abort();
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

// A scratch folder for this process (/dev/shm/pomona-fuzz-<tag>-<pid>, or under /tmp when
// /dev/shm is missing), emptied at start and removed at exit.
class ScratchDir {
 public:
  explicit ScratchDir(const char* tag) {
    std::error_code ec;
    const std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm" : "/tmp";
    dir_ = base / ("pomona-fuzz-" + std::string(tag) + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_, ec);
    std::filesystem::create_directories(dir_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string operator/(const std::string& name) const { return (dir_ / name).string(); }

 private:
  std::filesystem::path dir_;
};

inline void WriteFile(const std::string& path, const void* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) std::fprintf(stderr, "cannot write %s\n", path.c_str()), std::abort();
}

}  // namespace pomona_fuzz
