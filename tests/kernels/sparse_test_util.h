// Helpers shared by the sparse-kernel tests: random coordinates, device uploads of typed
// vectors, and a bridge that runs tools/train/sparse.py (PyTorch) on the same inputs.
#pragma once
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <string>
#include <unistd.h>
#include <vector>

#include "kernels/sparse/coord_hash.h"
#include "tests/harness.h"

namespace pomona::test {

// n random coordinates (batch < batches, |x|,|y|,|z| <= range, multiples of stride), unique,
// sorted by batch (as every sparse level is), in random order inside a batch.
inline std::vector<Coord> RandomCoords(size_t n, uint32_t batches, int32_t range, int32_t stride, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int32_t> d(-range / stride, range / stride);
  std::uniform_int_distribution<uint32_t> b(0, batches - 1);
  std::set<Coord> seen;
  std::vector<Coord> v;
  while (v.size() < n) {
    Coord c{int32_t(b(rng)), d(rng) * stride, d(rng) * stride, d(rng) * stride};
    if (seen.insert(c).second) v.push_back(c);
  }
  std::stable_sort(v.begin(), v.end(), [](const Coord& a, const Coord& c) { return a.b < c.b; });
  return v;
}

template <typename T>
std::unique_ptr<Buffer> UploadVec(const std::shared_ptr<Context>& ctx, const std::vector<T>& v, size_t min_count = 0) {
  return DeviceVector(ctx, v, min_count).value();
}
template <typename T>
std::vector<T> ReadVec(const Buffer& b, size_t n) {
  return b.Read<T>(n).value();
}

inline std::unique_ptr<Buffer> Counts(const std::shared_ptr<Context>& ctx, std::vector<uint32_t> c) {
  c.resize(std::max<size_t>(c.size(), 16), 0);
  return UploadVec(ctx, c);
}

// /usr/bin/python3 with PyTorch and the project's tools/train/sparse.py, if both exist. Where
// they do not (a gpu-check pack) a test leaves the PyTorch comparison out after its reference
// check, unless $POMONA_REQUIRE_PEERS (ctest) makes that a failure.
inline bool TorchAvailable() {
  static int ok = -1;
  if (ok < 0) {
    const auto src = SourceDir();
    ok = src && std::filesystem::exists(*src + "/tools/train/sparse.py") &&
         std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") == 0;
  }
  if (!ok && PeersRequired()) ADD_FAILURE() << "POMONA_REQUIRE_PEERS: no /usr/bin/python3 torch or tools/train/sparse.py";
  return ok == 1;
}

// Writes named raw arrays into a fresh temp dir, runs tests/kernels/sparse_torch_ref.py
// `op` on it, and returns the dir (outputs are raw files there).
inline std::string RunTorch(const std::string& op, const std::map<std::string, std::pair<const void*, size_t>>& arrays,
                            const std::string& args) {
  static int counter = 0;
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("pomona_sparse_" + std::to_string(::getpid()) + "_" + std::to_string(counter++))).string();
  std::filesystem::create_directories(dir);
  for (const auto& [name, a] : arrays) {
    std::ofstream f(dir + "/" + name, std::ios::binary);
    f.write(static_cast<const char*>(a.first), a.second);
  }
  const std::string src = SourceDir().value_or(".");
  const std::string cmd = "/usr/bin/python3 " + src + "/tests/kernels/sparse_torch_ref.py " + op + " " + dir + " " +
                          args + " > " + dir + "/log.txt 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    std::ifstream log(dir + "/log.txt");
    std::string all((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    ADD_FAILURE() << "torch reference failed: " << all;
  }
  return dir;
}

template <typename T>
std::vector<T> ReadRaw(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  const size_t bytes = f.tellg();
  f.seekg(0);
  std::vector<T> v(bytes / sizeof(T));
  f.read(reinterpret_cast<char*>(v.data()), bytes);
  return v;
}

}  // namespace pomona::test
