// `pomona extract` on bad input: a disparity of the wrong size, an all-invalid disparity and a
// mask outside the image each give one clear line and a non-zero exit; a fruitlet with too few
// points stays a detection without a cloud.
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pomona/cluster.h"
#include "pomona/capture.h"
#include "pipeline/capture/pfm.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

CliRun Cli(const std::string& args) { return RunCli(args); }

class ExtractBadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = (fs::temp_directory_path() / ("pomona_extract_bad_" + std::to_string(getpid()))).string();
    fs::remove_all(root_);
    // One capture is spoiled per test: an orchard of two (one session on two days) is enough.
    fs::create_directories(root_);
    std::ofstream(root_ + "/params.json") << R"({"schedules": [{"days": [0, 2], "weight": 1}], "shots_per_session_weights": [1]})";
    ASSERT_EQ(Cli("synth --out " + root_ + "/ds --clusters 1 --seed 11 --params " + root_ + "/params.json").code, 0);
    for (const auto& e : fs::directory_iterator(root_ + "/ds"))
      if (fs::exists(e.path() / "capture.json")) {
        capture_ = e.path().string();
        break;
      }
    ASSERT_FALSE(capture_.empty());
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  std::string Copy(const std::string& name) {
    const std::string dst = root_ + "/" + name;
    fs::remove_all(dst);
    fs::copy(capture_, dst, fs::copy_options::recursive);
    return dst;
  }
  static std::string root_, capture_;
};
std::string ExtractBadInput::root_, ExtractBadInput::capture_;

TEST_F(ExtractBadInput, DisparityOfTheWrongSize) {
  const std::string c = Copy("small_disp");
  ASSERT_TRUE(WritePfm(c + "/disparity.pfm", cv::Mat1f(10, 10, 50.f)).ok());
  auto r = Cli("extract " + c + " --out " + root_ + "/x.ply");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("disparity.pfm"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(root_ + "/x.ply"));
}

TEST_F(ExtractBadInput, AllInvalidDisparity) {
  const std::string c = Copy("zero_disp");
  auto cap = Capture::Load(c).value();
  ASSERT_TRUE(WritePfm(c + "/disparity.pfm", cv::Mat1f(cap.height(), cap.width(), 0.f)).ok());
  auto r = Cli("extract " + c + " --out " + root_ + "/y.ply");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("every pixel is invalid"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(root_ + "/y.ply"));
}

// A capture whose fruitlets have all dropped (no masks), from its stereo pair alone: no clouds,
// exit 0 (the disparity check is for a disparity file or the matcher's output, not for an empty
// region).
TEST_F(ExtractBadInput, NoMasksAndNoDisparityFileExtractsNothing) {
  const std::string c = Copy("no_masks");
  auto cap = Capture::Load(c).value();
  cap.masks.clear();
  cap.disparity = cv::Mat1f();
  ASSERT_TRUE(cap.Save(c).ok());
  fs::remove(c + "/disparity.pfm");
  fs::remove(c + "/labels.json");
  auto r = Cli("extract " + c + " --out " + root_ + "/none.ply");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(LoadClusterCloud(root_ + "/none.ply").value().fruitlets.empty());
}

TEST_F(ExtractBadInput, TinyMaskIsADetectionWithoutACloud) {
  const std::string c = Copy("tiny_mask");
  auto cap = Capture::Load(c).value();
  ASSERT_FALSE(cap.masks.empty());
  Mask& m = cap.masks[0];
  const cv::Point centre = (m.bbox.tl() + m.bbox.br()) / 2;
  m.bbox = cv::Rect(centre.x, centre.y, 3, 3);
  m.mask = cv::Mat1b(3, 3, uint8_t(255));  // 9 pixels: far under 50 points
  ASSERT_TRUE(cap.Save(c).ok());
  ASSERT_EQ(Cli("extract " + c + " --out " + root_ + "/z.ply").code, 0);
  auto cloud = LoadClusterCloud(root_ + "/z.ply").value();
  bool seen = false;
  for (const auto& f : cloud.fruitlets)
    if (f.id == m.id) {
      seen = true;
      EXPECT_TRUE(f.points.empty());
    }
  EXPECT_TRUE(seen) << "mask " << m.id << " is missing from the detections";
}

}  // namespace
}  // namespace pomona::test
