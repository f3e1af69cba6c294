// Synthetic acceptance of the extraction: on synthetic captures, with the disparity from the
// semi-global front end plus refinement (the capture's own disparity.pfm is ignored), the
// cloud centroid of each visible fruitlet lies within 1.5 mm (median over fruitlets) of the
// centroid of the same mask back-projected with the ground-truth disparity.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "kernels/cloud/backproject.h"
#include "pipeline/clouds/capture_clouds.h"
#include "tests/harness.h"

namespace pomona::test {

TEST_F(DeviceTest, SyntheticCentroidsWithinOneAndAHalfMillimetres) {
  const auto dir = std::filesystem::temp_directory_path() / ("pomona_extract_synth_" + std::to_string(FreshSeed()));
  const std::string cmd = std::string(POMONA_CLI) + " synth --out " + dir.string() + " --clusters 1 --seed 7 > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::vector<double> errors;
  int without_cloud = 0, captures = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (!e.is_directory() || captures >= 3) continue;
    auto cap = Capture::Load(e.path().string()).value();
    ASSERT_FALSE(cap.gt_disparity.empty());
    cap.disparity = cv::Mat1f();  // use the front end
    ++captures;
    auto res = ExtractCaptures(ctx, {&cap}).value();
    ASSERT_TRUE(res[0].computed_disparity);
    const auto& cam = *cap.camera;
    CloudImageGpu g;
    g.fx = float(cam.f()), g.fy = float(cam.P[5]), g.cx = float(cam.cx()), g.cy = float(cam.cy());
    g.baseline = float(cam.baseline()), g.zmax = 1.0f, g.width = cap.width(), g.row_end = cap.height();  // every row
    for (size_t m = 0; m < cap.masks.size(); ++m) {
      const auto& f = res[0].clouds.fruitlets[m];
      ASSERT_EQ(f.mask_id, cap.masks[m].id);
      cv::Point3d sum(0, 0, 0);
      int n = 0;
      for (const auto& p : cap.masks[m].Pixels()) {
        float xyz[3];
        if (Backproject::Reference(g, cap.gt_disparity(p.y, p.x), uint32_t(p.y * g.width + p.x), xyz))
          sum += cv::Point3d(xyz[0], xyz[1], xyz[2]), ++n;
      }
      if (n < 50) continue;  // not visible enough to have a cloud
      if (!f.has_cloud) {
        ++without_cloud;
        continue;
      }
      const cv::Point3d gt = sum * (1.0 / n), got = f.centroid + res[0].clouds.offset;
      errors.push_back(cv::norm(gt - got));
    }
  }
  std::filesystem::remove_all(dir);
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  std::printf("synthetic extraction: %zu fruitlets in %d captures, centroid error median %.3f mm, max %.3f mm, "
              "%d visible without a cloud\n",
              errors.size(), captures, median * 1e3, errors.back() * 1e3, without_cloud);
  EXPECT_LT(median, 0.0015);
}

}  // namespace pomona::test
