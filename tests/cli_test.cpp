// The pomona binary as a user runs it: --help, --version, devices (and --json) from any directory;
// associate, batch, eval and growth giving the same matches on both backends.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/cli_run.h"

namespace pomona::test {
namespace {

CliRun Exec(const std::string& args) { return RunCli(args); }

TEST(Cli, HelpAndVersion) {
  auto h = Exec("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("devices"), std::string::npos);
  EXPECT_NE(h.out.find("POMONA_DEVICE"), std::string::npos);
  auto v = Exec("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_EQ(v.out, std::string("pomona ") + POMONA_VERSION + "\n");
  auto u = Exec("frobnicate");
  EXPECT_NE(u.code, 0);
  EXPECT_NE(u.out.find("unknown command 'frobnicate'"), std::string::npos);
  // Bare `pomona` is a bad command line: the usage goes to stderr, nothing to stdout, exit 64.
  auto bare_out = RunCli("", "2>/dev/null");
  EXPECT_EQ(bare_out.code, 64);
  EXPECT_EQ(bare_out.out, "");
  auto bare_err = RunCli("", "2>&1 >/dev/null");
  EXPECT_NE(bare_err.out.find("usage: pomona <command>"), std::string::npos);
  EXPECT_NE(bare_err.out.find("exit codes"), std::string::npos);
}

// --device on any command picks the device as POMONA_DEVICE does; one missing its name is a
// usage error.
TEST(Cli, DeviceOptionPicksTheDevice) {
  auto r = Exec("devices --json --device cpu-native");
  ASSERT_EQ(r.code, 0) << r.out;
  auto j = nlohmann::json::parse(r.out.substr(r.out.find('[')));
  for (const auto& d : j)
    if (d["selected"].get<bool>()) EXPECT_EQ(d["type"], "cpu-native");
  auto bad = Exec("devices --device nonexistent-gpu");
  EXPECT_EQ(bad.code, 2);  // no such device: ErrorCode::kNoDevice
  EXPECT_NE(bad.out.find("nonexistent-gpu"), std::string::npos);
  EXPECT_EQ(Exec("devices --device").code, 64);
}

TEST(Cli, DevicesJsonListsTypesAndOneSelected) {
  auto r = Exec("devices --json");
  ASSERT_EQ(r.code, 0) << r.out;
  auto j = nlohmann::json::parse(r.out.substr(r.out.find('[')));
  ASSERT_TRUE(j.is_array());
  ASSERT_FALSE(j.empty());
  int selected = 0, natives = 0;
  for (const auto& d : j) {
    for (const char* key : {"index", "name", "type", "subgroup_size", "selected"}) EXPECT_TRUE(d.contains(key)) << key;
    const std::string t = d["type"];
    EXPECT_TRUE(t == "discrete" || t == "integrated" || t == "virtual" || t == "cpu" || t == "cpu-native" ||
                t == "other")
        << t;
    selected += d["selected"].get<bool>();
    natives += t == "cpu-native";
    if (d["name"].get<std::string>().find("llvmpipe") != std::string::npos) EXPECT_EQ(t, "cpu");
  }
  EXPECT_EQ(selected, 1);
  EXPECT_EQ(natives, 1);  // the native CPU backend is always listed
}

TEST(Cli, ForcedDeviceThatDoesNotExistFailsClearly) {
  auto r = Exec("devices");
  ASSERT_EQ(r.code, 0);
  auto bad = Exec("devices --json 2>&1; POMONA_DEVICE=nonexistent-gpu " POMONA_CLI " devices");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("nonexistent-gpu"), std::string::npos);
}

// The same matches from the shipped transformer on the native CPU backend and on lavapipe
// (Vulkan), command by command: associate (extraction and matching on the device), batch and
// eval (clouds extracted once by extract-dataset), growth (tracks from those clouds). Each
// command gets POMONA_DEVICE itself, so the outer one does not matter. Match ids, unmatched
// ids, tracks and scores derived from the ids must be equal; a match's probability may differ
// in the last float bits between backends (1e-4 allowed).
std::string ReadAll(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void ExpectSameAssociation(const nlohmann::json& x, const nlohmann::json& y, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(x.at("matches").size(), y.at("matches").size()) << x.dump() << "\n" << y.dump();
  for (size_t i = 0; i < x["matches"].size(); ++i) {
    const auto &mx = x["matches"][i], &my = y["matches"][i];
    EXPECT_EQ(mx.at("a_mask"), my.at("a_mask")) << i;
    EXPECT_EQ(mx.at("b_mask"), my.at("b_mask")) << i;
    EXPECT_NEAR(mx.at("score").get<double>(), my.at("score").get<double>(), 1e-4) << i;
  }
  EXPECT_EQ(x.at("unmatched_a"), y.at("unmatched_a"));
  EXPECT_EQ(x.at("unmatched_b"), y.at("unmatched_b"));
}

TEST(Cli, BackendsGiveIdenticalMatches) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("pomona_cli_backends_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string ds = (dir / "ds").string();
  auto sh = [&](const std::string& device, const std::string& args, const std::string& out) {
    // Both backends in fp32: on CPUs with bf16 products the native backend's default rounds the
    // encoder's and the transformer's GEMM inputs to bf16 (MatcherMatchesShippedGoldenInBf16
    // holds that to the golden pairs), which this comparison of the two backends is not about.
    const std::string cmd = "cd /tmp && env POMONA_PRECISION=fp32 POMONA_DEVICE=" + device + " " + POMONA_CLI + " " + args + " > " + out +
                            " 2> " + (dir / "stderr.txt").string();
    const auto t0 = std::chrono::steady_clock::now();
    const int st = std::system(cmd.c_str());
    std::printf("%-10s %-15s %5.1f s\n", device.c_str(), args.substr(0, args.find(' ')).c_str(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << cmd << "\n" << ReadAll((dir / "stderr.txt").string());
    return WIFEXITED(st) && WEXITSTATUS(st) == 0;
  };
  if (std::system(("env POMONA_DEVICE=llvmpipe " POMONA_CLI " devices > /dev/null 2>&1")) != 0) {
    fs::remove_all(dir);
    GTEST_SKIP() << "no lavapipe (mesa-vulkan-drivers) here";
  }
  // One cluster over its dates; clouds for batch, eval and growth extracted once.
  ASSERT_TRUE(sh("cpu-native", "synth --out " + ds + " --clusters 1 --seed 3", "/dev/null"));
  ASSERT_TRUE(sh("cpu-native", "extract-dataset " + ds, "/dev/null"));
  const auto pairs = nlohmann::json::parse(ReadAll(ds + "/pairs.json"));
  ASSERT_FALSE(pairs.empty());

  std::map<std::string, std::map<std::string, nlohmann::json>> out;  // command -> device -> output
  for (const std::string device : {"cpu-native", "llvmpipe"}) {
    const std::string o = (dir / device).string();
    // lavapipe's run writes to stdout (--out -), the native one to the file: the same JSON.
    const bool to_stdout = device == "llvmpipe";
    ASSERT_TRUE(sh(device, "associate " + ds + "/" + pairs[0]["a"].get<std::string>() + " " + ds + "/" +
                               pairs[0]["b"].get<std::string>() + " --out " + (to_stdout ? "-" : o + "_assoc.json"),
                   to_stdout ? o + "_assoc.json" : "/dev/null"));
    out["associate"][device] = nlohmann::json::parse(ReadAll(o + "_assoc.json"));
    ASSERT_TRUE(sh(device, "batch " + ds + " --out " + o + "_batch.jsonl", "/dev/null"));
    std::ifstream lines(o + "_batch.jsonl");
    out["batch"][device] = nlohmann::json::array();
    for (std::string line; std::getline(lines, line);) out["batch"][device].push_back(nlohmann::json::parse(line));
    ASSERT_TRUE(sh(device, "eval " + ds + " --split all --json", o + "_eval.json"));
    out["eval"][device] = nlohmann::json::parse(ReadAll(o + "_eval.json"));
    ASSERT_TRUE(sh(device, "growth " + ds + " --json", o + "_growth.json"));
    out["growth"][device] = nlohmann::json::parse(ReadAll(o + "_growth.json"));
  }

  const auto& assoc = out["associate"];
  EXPECT_FALSE(assoc.at("cpu-native").at("matches").empty());
  ExpectSameAssociation(assoc.at("cpu-native"), assoc.at("llvmpipe"), "associate");

  const auto &bn = out["batch"]["cpu-native"], &bl = out["batch"]["llvmpipe"];
  ASSERT_EQ(bn.size(), pairs.size());
  ASSERT_EQ(bl.size(), pairs.size());
  for (size_t i = 0; i < bn.size(); ++i) {
    EXPECT_EQ(bn[i].at("a"), bl[i].at("a"));
    EXPECT_EQ(bn[i].at("b"), bl[i].at("b"));
    ExpectSameAssociation(bn[i], bl[i], "batch " + bn[i]["a"].get<std::string>() + " " + bn[i]["b"].get<std::string>());
  }
  // The batch's first pair is the pair associate ran, from the cached clouds.
  ExpectSameAssociation(bn[0], assoc.at("cpu-native"), "batch vs associate");

  // Precision / recall / F1 count matched ids only: equal to the last bit.
  const auto &en = out["eval"]["cpu-native"], &el = out["eval"]["llvmpipe"];
  EXPECT_EQ(en.at("overall"), el.at("overall"));
  EXPECT_EQ(en.at("by_day_gap"), el.at("by_day_gap"));
  EXPECT_EQ(en.at("overall").at("pairs").get<size_t>(), pairs.size());

  // Tracks: the same detection of the same capture on every date of every fruitlet, and so the
  // same diameters, growth rates and predictions.
  const auto &gn = out["growth"]["cpu-native"], &gl = out["growth"]["llvmpipe"];
  EXPECT_EQ(gn.at("associations"), gl.at("associations"));
  EXPECT_GT(gn.at("associations").get<int>(), 0);
  EXPECT_EQ(gn.at("clusters"), gl.at("clusters"));
  EXPECT_EQ(gn.at("samples"), gl.at("samples"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pomona::test
