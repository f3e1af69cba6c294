// Bad input, command by command, as a user meets it: each case spoils one file of a small
// synthetic dataset (truncated, empty, garbage, wrong JSON types, NaN and absurd numbers, masks
// that do not fit the image) and runs one command on it. Every case must exit 1 with one line
// on stderr that names the spoiled file, and leave no output behind. Odd but legal input (no
// masks, NaN and Inf disparity pixels) must work.
#include <gtest/gtest.h>

#include "pipeline/matcher/model_path.h"
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli_run.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

// stderr only (stdout to /dev/null), on the native backend: bad input is the same on both.
CliRun Exec(const std::string& args) { return RunCli(args, "2>&1 >/dev/null", "POMONA_DEVICE=cpu-native"); }

std::string Read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
void Write(const fs::path& p, const std::string& text) { WriteText(p.string(), text); }

// The last line of stderr (progress lines may come before it) and how many error lines there are.
std::string LastLine(const std::string& err) {
  std::string s = err;
  while (!s.empty() && s.back() == '\n') s.pop_back();
  const size_t nl = s.rfind('\n');
  return nl == std::string::npos ? s : s.substr(nl + 1);
}

class CliBadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("pomona_cli_bad_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    const auto r = Exec("synth --out " + (root_ / "D").string() + " --clusters 1 --seed 5");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  // A fresh copy of the dataset for one case; of its first two dates' first captures only
  // when the case needs no dataset (copying less keeps the battery fast).
  fs::path Fresh(const std::string& name, bool whole = true) {
    const fs::path d = root_ / name;
    fs::remove_all(d);
    if (whole) {
      fs::copy(root_ / "D", d, fs::copy_options::recursive);
      return d;
    }
    fs::create_directories(d);
    for (const auto& c : {FirstCapture(root_ / "D"), SecondCapture(root_ / "D", FirstCapture(root_ / "D"))})
      fs::copy(root_ / "D" / c, d / c, fs::copy_options::recursive);
    return d;
  }
  // The last capture of another date than `first`'s (for two-capture commands).
  static std::string SecondCapture(const fs::path& d, const std::string& first) {
    std::string second;
    for (const auto& e : fs::directory_iterator(d))
      if (fs::exists(e.path() / "capture.json") && e.path().filename().string().substr(0, 16) != first.substr(0, 16))
        second = std::max(second, e.path().filename().string());
    return second;
  }
  static std::string FirstCapture(const fs::path& d) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(d))
      if (fs::exists(e.path() / "capture.json")) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names.front();
  }
  static fs::path root_;
};
fs::path CliBadInput::root_;

struct BadCase {
  std::string name;
  std::string file;                                    // relative to the capture (or the dataset, with '/')
  std::function<std::string(const std::string&)> spoil;  // old content -> new content
  std::string command;                                 // {D}: dataset, {C}: capture, {O}: output path
  std::string output;                                  // relative to the case folder; must not exist after
};

std::string Replace(std::string s, const std::string& a, const std::string& b) {
  for (size_t at; (at = s.find(a)) != std::string::npos;) s.replace(at, a.size(), b);
  return s;
}

std::string EditJson(const std::string& text, const std::function<void(nlohmann::json&)>& f) {
  auto j = nlohmann::json::parse(text);
  f(j);
  return j.dump();
}

TEST_F(CliBadInput, EveryCommandRefusesBadInputInOneLineAndLeavesNothing) {
  std::mt19937 rng(::getpid());
  auto truncate = [&](const std::string& s) {  // a random cut in the first half
    return s.substr(0, std::uniform_int_distribution<size_t>(1, std::max<size_t>(1, s.size() / 2))(rng));
  };
  auto empty = [](const std::string&) { return std::string(); };
  auto garbage = [&](const std::string&) {
    std::string g(64 + rng() % 512, ' ');
    for (auto& c : g) c = static_cast<char>(rng() % 256);
    return g;
  };
  const std::string extract = "extract {C} --out {O}";
  std::vector<BadCase> cases = {
      {"capture_json_truncated", "capture.json", truncate, extract, "out.ply"},
      {"capture_json_empty", "capture.json", empty, extract, "out.ply"},
      {"capture_json_garbage", "capture.json", garbage, extract, "out.ply"},
      {"capture_json_date_type", "capture.json",
       [](const std::string& s) { return EditJson(s, [](nlohmann::json& j) { j["date"] = 20220521; }); }, extract,
       "out.ply"},
      {"capture_json_tag_type", "capture.json",
       [](const std::string& s) { return EditJson(s, [](nlohmann::json& j) { j["tag_id"] = "zero"; }); }, extract,
       "out.ply"},
      {"capture_json_bad_date", "capture.json",
       [](const std::string& s) { return EditJson(s, [](nlohmann::json& j) { j["date"] = "2022-13-45"; }); },
       extract, "out.ply"},
      {"camera_info_empty", "camera_info.yml", empty, extract, "out.ply"},
      {"masks_json_truncated", "masks.json", truncate, extract, "out.ply"},
      {"masks_json_garbage", "masks.json", garbage, extract, "out.ply"},
      {"masks_json_not_a_list", "masks.json", [](const std::string&) { return std::string("{\"masks\": 3}"); },
       extract, "out.ply"},
      {"mask_of_another_size", "masks.json",
       [](const std::string& s) {
         return EditJson(s, [](nlohmann::json& j) { j[0]["segmentation"]["size"] = {10, 10}; });
       },
       extract, "out.ply"},
      {"mask_run_beyond_any_image", "masks.json",
       [](const std::string& s) {
         return EditJson(s, [](nlohmann::json& j) {
           j[0]["segmentation"]["counts"] = nlohmann::json::array({5000000000LL});
         });
       },
       extract, "out.ply"},
      {"mask_negative_run", "masks.json",
       [](const std::string& s) {
         return EditJson(s, [](nlohmann::json& j) { j[0]["segmentation"]["counts"] = nlohmann::json::array({-3}); });
       },
       extract, "out.ply"},
      {"left_png_empty", "left.png", empty, extract, "out.ply"},
      {"left_png_truncated", "left.png", truncate, extract, "out.ply"},
      {"disparity_truncated", "disparity.pfm", truncate, extract, "out.ply"},
      {"disparity_terabytes", "disparity.pfm",
       [](const std::string&) { return std::string("Pf\n100000000 100000000\n-1\n"); }, extract, "out.ply"},
      {"disparity_negative_size", "disparity.pfm", [](const std::string&) { return std::string("Pf\n-5 10\n-1\n"); },
       extract, "out.ply"},
      {"disparity_nan_scale", "disparity.pfm",
       [](const std::string& s) { return Replace(s.substr(0, 32), "-1", "nan") + s.substr(32); }, extract, "out.ply"},
      {"disparity_all_invalid", "disparity.pfm",
       [](const std::string& s) {
         const size_t h = s.find('\n', s.find('\n', s.find('\n') + 1) + 1) + 1;  // after three header lines
         std::string o = s;
         for (size_t i = h; i + 4 <= o.size(); i += 4) {
           const float nan = std::nanf("");
           std::memcpy(&o[i], &nan, 4);
         }
         return o;
       },
       extract, "out.ply"},
      {"labels_json_garbage", "labels.json", garbage, extract, "out.ply"},
      {"pairs_json_garbage", "/pairs.json", garbage, "batch {D} --out {O}", "out.jsonl"},
      {"pairs_json_truncated", "/pairs.json", truncate, "batch {D} --out {O}", "out.jsonl"},
      {"pairs_json_wrong_shape", "/pairs.json", [](const std::string&) { return std::string("{\"pairs\": 5}"); },
       "batch {D} --out {O}", "out.jsonl"},
      {"pairs_json_name_type", "/pairs.json",
       [](const std::string&) { return std::string("[{\"a\": 5, \"b\": \"x\", \"day_gap\": 1, \"split\": \"test\"}]"); },
       "batch {D} --out {O}", "out.jsonl"},
      {"pairs_json_unknown_capture", "/pairs.json",
       [](const std::string&) {
         return std::string("[{\"a\": \"nope\", \"b\": \"nada\", \"day_gap\": 1, \"split\": \"test\"}]");
       },
       "batch {D} --out {O}", "out.jsonl"},
      {"eval_labels_garbage", "labels.json", garbage, "eval {D} --split all", ""},
      {"eval_pairs_empty", "/pairs.json", empty, "eval {D} --split all", ""},
      {"stats_pairs_garbage", "/pairs.json", garbage, "dataset-stats {D}", ""},
      {"associate_capture_json_garbage", "capture.json", garbage, "associate {C} {C2} --out {O}", "out.json"},
      {"associate_masks_truncated", "masks.json", truncate, "associate {C} {C2} --out {O}", "out.json"},
      {"growth_capture_bad_date", "capture.json",
       [](const std::string& s) { return EditJson(s, [](nlohmann::json& j) { j["date"] = "21.05.2022"; }); },
       "growth {C} {C2} --csv {O}", "out.csv"},
      {"model_garbage", "/model.safetensors", garbage, "eval {D} --split all --model {D}/model.safetensors", ""},
      {"model_truncated", "/model.safetensors",
       [](const std::string&) { return Read(FindModelFile("pomona_assoc.safetensors").value()).substr(0, 4000); },
       "associate {C} {C2} --out {O} --model {D}/model.safetensors", "out.json"},
      {"synth_params_wrong_type", "/params.json", [](const std::string&) { return std::string("{\"clusters\": \"many\"}"); },
       "synth --out {O} --params {D}/params.json", "synth_out"},
      {"synth_params_absurd", "/params.json", [](const std::string&) { return std::string("{\"clusters\": 1e12}"); },
       "synth --out {O} --params {D}/params.json", "synth_out"},
      {"trackplant_garbage", "/tp/1_plant_D01.txt", garbage, "import-trackplant {D}/tp --out {O}", "imported"},
      {"disparity_cmd_left_png_garbage", "left.png", garbage,
       "disparity {C}/left.png {C}/right.png --out {O}", "out.pfm"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path d = Fresh(c.name, c.command.find("{D}") != std::string::npos);
    const std::string cap = FirstCapture(d), second = SecondCapture(d, cap);
    const bool in_dataset = c.file[0] == '/';
    const fs::path target = in_dataset ? d / c.file.substr(1) : d / cap / c.file;
    fs::create_directories(target.parent_path());
    Write(target, c.spoil(fs::exists(target) ? Read(target) : std::string()));
    const fs::path out = d / (c.output.empty() ? "unused" : c.output);
    std::string cmd = Replace(Replace(Replace(Replace(c.command, "{D}", d.string()), "{C2}", (d / second).string()),
                                      "{C}", (d / cap).string()),
                              "{O}", out.string());
    const CliRun r = Exec(cmd);
    EXPECT_EQ(r.code, 1) << cmd << "\n" << r.out;
    const std::string line = LastLine(r.out);
    EXPECT_NE(line.find(target.filename().string()), std::string::npos) << "the error names the file: " << r.out;
    EXPECT_EQ(line.find("pomona "), 0u) << r.out;
    EXPECT_EQ(r.out.find("terminate"), std::string::npos) << r.out;
    if (!c.output.empty()) {
      EXPECT_FALSE(fs::exists(out)) << out << " left behind";
      for (const auto& e : fs::directory_iterator(out.parent_path()))
        EXPECT_EQ(e.path().filename().string().find(out.filename().string() + "."), std::string::npos)
            << "temporary " << e.path() << " left behind";
    }
    fs::remove_all(d);
  }
}

TEST_F(CliBadInput, OddButLegalInputWorks) {
  const fs::path d = Fresh("legal", false);
  const std::string cap = FirstCapture(d);
  // a capture with no masks: no fruitlets, a valid (empty) clouds file
  Write(d / cap / "masks.json", "[]");
  fs::remove(d / cap / "labels.json");
  auto r = Exec("extract " + (d / cap).string() + " --out " + (d / "none.ply").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(d / "none.ply"));
  // disparity with NaN and Inf pixels among valid ones
  const fs::path d2 = Fresh("legal_nan", false);
  const fs::path pfm = d2 / cap / "disparity.pfm";
  std::string s = Read(pfm);
  const size_t h = s.find('\n', s.find('\n', s.find('\n') + 1) + 1) + 1;
  const float nan = std::nanf(""), inf = INFINITY;
  for (size_t i = h, k = 0; i + 4 <= s.size(); i += 4, ++k) {
    if (k % 7 == 0) std::memcpy(&s[i], &nan, 4);
    if (k % 11 == 1) std::memcpy(&s[i], &inf, 4);
  }
  Write(pfm, s);
  r = Exec("extract " + (d2 / cap).string() + " --out " + (d2 / "nan.ply").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(d2 / "nan.ply"));
}

}  // namespace
}  // namespace pomona::test
