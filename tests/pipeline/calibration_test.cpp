// The synthetic orchard's difficulty calibration, kept as a test: with the default parameters,
// ICP-Assoc (the paper's first baseline) must score near its figure on the paper's real
// orchard, mean per-pair F1 89.5 +- 3. The full check is the default-size test split (see
// docs/calibration.md); here a 5-cluster orchard runs the same path end to end (synth ->
// extract-dataset on the device -> eval), so the band is wider for the smaller sample. The old,
// uncalibrated defaults (25 deg view changes, 5 % false detections) scored about 52 %.
#include <unistd.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "tests/harness.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

TEST(Calibration, IcpAssocOnDefaultOrchardIsNearThePapersFigure) {
  const fs::path dir = fs::temp_directory_path() / ("pomona_calibration_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const std::string cli = POMONA_CLI, ds = (dir / "orchard").string();
  // Seed fixed: same seed, same bytes, so the figure is reproducible (and printed).
  ASSERT_EQ(Sh(cli + " synth --out " + ds + " --clusters 5 --seed 5 > /dev/null"), 0);
  ASSERT_EQ(Sh(cli + " extract-dataset " + ds + " > /dev/null"), 0);
  ASSERT_EQ(Sh(cli + " eval " + ds + " --method icp --split all --json > " + (dir / "icp.json").string() + " 2>/dev/null"), 0);
  const auto j = nlohmann::json::parse(Slurp((dir / "icp.json").string()));
  const double f1 = 100 * j["overall"]["f1"].get<double>();
  std::printf("ICP-Assoc on the 5-cluster default orchard: %d pairs, F1 %.1f %% (P %.1f R %.1f)\n",
              j["overall"]["pairs"].get<int>(), f1, 100 * j["overall"]["precision"].get<double>(),
              100 * j["overall"]["recall"].get<double>());
  EXPECT_GT(j["overall"]["pairs"].get<int>(), 100);
  EXPECT_NEAR(f1, 89.5, 6.0) << "the orchard's difficulty moved away from its calibration";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pomona::test
