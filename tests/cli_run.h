// Test helpers for tests that run the pomona binary or write scratch files: one way to run the
// CLI as a user does, and scratch folders that go away with the test process.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace pomona::test {

struct CliRun {
  int code;
  std::string out;
};

// `ENV pomona ARGS` from /tmp (the binary must not need the source tree); `streams` says what
// is read: "2>&1" both streams, "2>&1 >/dev/null" stderr alone.
inline CliRun RunCli(const std::string& args, const std::string& streams = "2>&1", const std::string& env = "") {
  const std::string cmd = "cd /tmp && " + env + (env.empty() ? "" : " ") + POMONA_CLI + " " + args + " " + streams;
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

// A fresh folder /tmp/<prefix><tag>_<pid>, removed when the test process exits (each ctest
// case is one process).
inline std::string TempDir(const std::string& prefix, const std::string& tag) {
  struct Made {
    std::vector<std::filesystem::path> dirs;
    ~Made() {
      std::error_code ec;
      for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Made made;
  const auto p = std::filesystem::temp_directory_path() / (prefix + tag + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  made.dirs.push_back(p);
  return p.string();
}

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

}  // namespace pomona::test
