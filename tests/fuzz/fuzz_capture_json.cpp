// Feeds the input as capture.json to Capture::Load, in two minimal capture folders that
// Capture::Save builds once per process: an image capture (camera_info.yml, 8x6 left/right.png,
// masks.json, disparity.pfm, labels.json naming gt_disparity.pfm) and a scan capture
// (clouds.ply, labels.json). Each input overwrites only the two capture.json files.
#include <cstdint>
#include <cstdlib>

#include "pomona/capture.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

struct Captures {
  pomona_fuzz::ScratchDir scratch{"capture"};
  const std::string image = scratch / "image", scan = scratch / "scan";

  Captures() {
    pomona::Capture c;
    c.cluster_id = "cluster_1";
    c.tag_id = 7;
    c.date = "2023-05-18";
    c.camera = pomona::CameraInfo::FromIntrinsics(8, 6, 10.0, 4.0, 3.0, 0.06);
    c.left = cv::Mat3b(6, 8, cv::Vec3b(20, 80, 40));
    c.right = c.left.clone();
    cv::Mat1b full(6, 8, uint8_t(0));
    full(cv::Rect(2, 1, 3, 2)) = 255;
    c.masks = {pomona::Mask::FromFullFrame(1, full)};
    c.disparity = cv::Mat1f(6, 8, 2.5f);
    c.gt_disparity = c.disparity.clone();
    pomona::Labels l;
    l.detection_fruitlet[1] = 0;
    l.gt_disparity = "gt_disparity.pfm";
    c.labels = l;
    if (!c.Save(image).ok()) std::abort();

    pomona::Capture s;
    s.cluster_id = "maize_plant1";
    s.date = "2020-01-02";
    s.camera_info_file = "";
    s.clouds = pomona::PlyCloud{{{0, 0, 0}, {0.1f, 0.2f, 0.3f}, {1, 1, 1}}, {0, 2, 2}, {"fuzz"}};
    pomona::Labels sl;
    sl.detection_fruitlet = {{0, 0}, {2, 2}};
    s.labels = sl;
    if (!s.Save(scan).ok()) std::abort();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Captures captures;
  for (const std::string* dir : {&captures.image, &captures.scan}) {
    pomona_fuzz::WriteFile(*dir + "/capture.json", data, size);
    (void)pomona::Capture::Load(*dir, /*load_images=*/true);
  }
  return 0;
}
