// pomona disparity LEFT RIGHT --out D.pfm [--camera-info F] [--no-refine] [--matcher census|opencv]
//   [--min-disparity N --num-disparities N]: the semi-global front end on a rectified pair,
//   refined on the device (bilateral, left-right check, discontinuity filter).
#include <cstdio>
#include <string>

#include "pomona/camera_info.h"
#include "pipeline/capture/image_file.h"
#include "pipeline/capture/pfm.h"
#include "pipeline/stereo/refine.h"
#include "pipeline/stereo/sgbm.h"
#include "runtime/context.h"
#include "tools/pomona/args.h"
#include "tools/pomona/command.h"

namespace {

const char* kUsage =
    "usage: pomona disparity LEFT RIGHT --out D.pfm [--camera-info F] [--no-refine]\n"
    "                        [--matcher census|opencv] [--min-disparity N] [--num-disparities N]\n";

int Disparity(const std::vector<std::string>& argv) {
  using namespace pomona;
  cli::Args args(argv, {"--out", "--camera-info", "--min-disparity", "--num-disparities", "--matcher"}, {"--no-refine"});
  if (args.has("--help")) {
    std::printf(
        "%s"
        "Semi-global matching of a rectified pair (census SGM, or OpenCV's StereoSGBM with\n"
        "--matcher opencv, whose --num-disparities is a multiple of 16), then bilateral filter,\n"
        "left-right check and depth-discontinuity filter on the Vulkan device. With --camera-info\n"
        "the search band covers 0.15-0.5 m; without it [0, width/6). Writes a PFM, 0 = invalid.\n",
        kUsage);
    return 0;
  }
  if (!args.ok() || args.positional().size() != 2 || !args.has("--out")) {
    std::fprintf(stderr, "pomona disparity: %s\n%s", args.ok() ? "expected LEFT RIGHT and --out" : args.error().c_str(), kUsage);
    return cli::kExitUsage;
  }
  const auto min_opt = args.integer("--min-disparity", -1, 0), num_opt = args.integer("--num-disparities", -1, 1);
  for (const auto* r : {&min_opt, &num_opt})
    if (!r->ok()) return std::fprintf(stderr, "pomona disparity: %s\n", r->error().c_str()), cli::kExitUsage;
  const std::vector<std::string>& pos = args.positional();
  const std::string out = args.get("--out"), cam_file = args.get("--camera-info");
  const bool refine = !args.has("--no-refine");
  const int min_d = static_cast<int>(*min_opt), num_d = static_cast<int>(*num_opt);
  SgbmOptions sopt;
  const auto matcher = cli::MatcherOption(args);
  if (!matcher.ok()) return std::fprintf(stderr, "pomona disparity: %s\n%s", matcher.error().c_str(), kUsage), cli::kExitUsage;
  sopt.matcher = *matcher;
  cv::Mat left, right;
  for (auto [path, img] : {std::pair{&pos[0], &left}, std::pair{&pos[1], &right}}) {
    auto r = ReadImage(*path);
    if (!r.ok()) return std::fprintf(stderr, "pomona disparity: %s\n", r.error().c_str()), cli::kExitError;
    *img = std::move(*r);
  }
  DisparityBand band = DefaultBand(left.cols);
  if (!cam_file.empty()) {
    auto cam = CameraInfo::Load(cam_file);
    if (!cam.ok()) {
      std::fprintf(stderr, "pomona disparity: %s\n", cam.error().c_str());
      return cli::kExitError;
    }
    if (cam->width && (cam->width != left.cols || cam->height != left.rows)) {
      std::fprintf(stderr, "pomona disparity: %s: camera is %dx%d, the images are %dx%d\n", cam_file.c_str(),
                   cam->width, cam->height, left.cols, left.rows);
      return cli::kExitError;
    }
    band = BandFromRig(cam->f(), cam->baseline());
  }
  if (min_d >= 0) band.min_disparity = min_d;
  if (num_d > 0) band.num_disparities = num_d;
  const cv::Rect roi(0, 0, left.cols, left.rows);
  auto views = MatchBand(left, right, roi, band, sopt, refine);
  if (!views.ok()) {
    std::fprintf(stderr, "pomona disparity: %s\n", views.error().c_str());
    return cli::kExitError;
  }
  cv::Mat1f result = views->left;
  if (refine) {
    auto ctx = Context::Create();
    if (!ctx.ok()) {
      std::fprintf(stderr, "pomona: %s\n", ctx.error().c_str());
      return cli::kExitNoDevice;
    }
    auto refiner = DisparityRefiner::Create(*ctx);
    if (!refiner.ok()) {
      std::fprintf(stderr, "pomona disparity: %s\n", refiner.error().c_str());
      return cli::kExitError;
    }
    auto r = refiner->Run({views->left}, {views->right});
    if (!r.ok()) {
      std::fprintf(stderr, "pomona disparity: %s\n", r.error().c_str());
      return cli::kExitError;
    }
    result = (*r)[0];
  }
  auto st = WritePfm(out, result);
  if (!st.ok()) {
    std::fprintf(stderr, "pomona disparity: %s\n", st.error().c_str());
    return cli::kExitError;
  }
  return 0;
}

}  // namespace

POMONA_COMMAND("disparity", "semi-global disparity of a rectified pair, refined on the device", Disparity);
