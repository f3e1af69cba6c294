// Vulkan vs PyTorch parity of the whole matcher (shape encoder + transformer + assignment) on a
// randomly initialised model + golden written by tests/pipeline/matcher_golden.py with the
// project's tools/train code, so the test covers the real PyTorch model before any training.
#include <cstdlib>
#include <filesystem>

#include "pomona/matcher.h"
#include "tests/cli_run.h"
#include "tests/harness.h"
#include "tests/matcher/golden.h"

namespace pomona::test {

namespace {

std::string RandomModelDir() {
  static std::string dir = [] {
    const std::string d = TempDir("pomona_matcher", "");  // removed when the test process exits
    const std::string cmd = "/usr/bin/python3 " + SourceDir().value_or("/nonexistent") +
                            "/tests/pipeline/matcher_golden.py " + d + " 12 " + std::to_string(FreshSeed() % 100000) +
                            " > " + d + "/log.txt 2>&1";
    if (std::system(cmd.c_str()) != 0) return std::string();
    return d;
  }();
  return dir;
}

bool HaveTorchModel() {
  return std::filesystem::exists(SourceDir().value_or("/nonexistent") + "/tools/train/model.py") &&
         std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") == 0;
}

}  // namespace

TEST_F(DeviceTest, MatcherMatchesPyTorchRandomModel) {
  ForEachBackend([&] {
    if (!HaveTorchModel()) GTEST_SKIP() << "no /usr/bin/python3 torch or tools/train/model.py";
    const std::string d = RandomModelDir();
    ASSERT_FALSE(d.empty()) << "matcher_golden.py failed";
    CheckParity(ctx, d + "/random.safetensors", d + "/random.golden.safetensors");
  }, /*other_schedules=*/false);  // the matcher under the other schedules: MatcherMatchesShippedGolden
}

TEST_F(DeviceTest, MatcherRejectsMisfitTensorByName) {
  if (!HaveTorchModel()) GTEST_SKIP() << "no /usr/bin/python3 torch or tools/train/model.py";
  const std::string d = RandomModelDir();
  ASSERT_FALSE(d.empty());
  auto m = Matcher::Load(ctx, d + "/bad.safetensors");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("layers.1.cross_block.attn.k.weight"), std::string::npos) << m.error();
}

}  // namespace pomona::test
