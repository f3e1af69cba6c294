// The pomona binary as a user runs it: --help, --version, devices (and --json) from any directory.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace pomona::test {
namespace {

struct Run {
  int code;
  std::string out;
};

Run Exec(const std::string& args) {
  // From /tmp: the binary must not need the source tree.
  const std::string cmd = std::string("cd /tmp && ") + POMONA_CLI + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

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
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("nonexistent-gpu"), std::string::npos);
}

}  // namespace
}  // namespace pomona::test
