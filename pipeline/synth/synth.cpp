#include "pipeline/synth/synth.h"

#include <atomic>
#include <filesystem>
#include <mutex>
#include <thread>

#include "pipeline/capture/file_util.h"
#include "pipeline/synth/detector.h"
#include "pipeline/synth/handheld_rig.h"
#include "pipeline/synth/orchard.h"
#include "pipeline/synth/render.h"
#include "pipeline/synth/schedule.h"
#include "pipeline/synth/stereo_noise.h"

namespace fs = std::filesystem;

namespace pomona {

const CameraInfo& RigCatalog::For(const std::string& date) const {
  const CameraInfo* best = &fallback;
  int best_gap = 1 << 30;
  for (const auto& [d, cam] : by_date) {
    auto gap = DaysBetween(d, date);
    if (gap.ok() && std::abs(*gap) < best_gap) best_gap = std::abs(*gap), best = &cam;
  }
  return *best;
}

Result<RigCatalog> LoadRigs(const SynthParams& p) {
  RigCatalog rigs;
  rigs.fallback = CameraInfo::FromIntrinsics(p.width, p.height, p.f_px, p.cx_px, p.cy_px, p.baseline_m);
  if (p.camera_info_dir.empty()) {
    if (p.rig == "custom") {
      rigs.source = "custom rig (width, height, f_px, cx_px, cy_px, baseline_m)";
    } else {
      rigs.by_date = HandheldRig();
      rigs.source = "built-in hand-held rig (" + std::to_string(rigs.by_date.size()) + " dates, nearest date)";
    }
    return rigs;
  }
  const fs::path dir = fs::path(p.camera_info_dir) / "handheld";
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".yml") files.push_back(e.path());
  if (ec) return Fail(dir.string() + ": cannot read the rig folder: " + ec.message());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::string date = f.stem().string();  // YYYY_MM_DD
    std::replace(date.begin(), date.end(), '_', '-');
    if (!IsValidDate(date)) continue;
    POMONA_ASSIGN(CameraInfo cam, CameraInfo::Load(f.string()));
    // Synthetic images are rendered rectified: keep only P, as the built-in rig does.
    rigs.by_date.push_back({date, CameraInfo::FromProjection(cam.width, cam.height, cam.P)});
  }
  if (rigs.by_date.empty()) return Fail(dir.string() + ": no YYYY_MM_DD.yml camera_info files");
  rigs.source = dir.string() + " (" + std::to_string(rigs.by_date.size()) + " files, nearest date)";
  return rigs;
}

Result<Capture> SynthesizeCapture(const SynthParams& p, const RigCatalog& rigs, int cluster, int session, int day,
                                  int shot, const std::string& date) {
  using namespace synth;
  const ClusterModel model = MakeCluster(p, cluster);
  const WorldState world = BuildWorld(model, p, day, session);
  const CameraInfo& cam = rigs.For(date);
  const Intrinsics K{cam.width, cam.height, cam.f(), cam.cx(), cam.cy()};
  const double B = cam.baseline();
  const CameraPose pose = ChooseCamera(model, world, p, K, session, shot);
  const uint64_t cap_seed = HashCombine(model.seed, static_cast<uint64_t>(session) * 64 + shot + 0x9000);
  Rng rng(cap_seed);

  // The flash sits between the lenses; its power is set for the working distance.
  ShadingParams sp;
  sp.flash_ref_dist = p.flash_ref_dist;
  sp.exposure = p.exposure * (pose.distance * pose.distance) / (p.flash_ref_dist * p.flash_ref_dist) * rng.Uniform(0.85, 1.15);
  sp.ambient = p.ambient;
  sp.noise_sd = p.noise_sd;
  sp.noise_shot = p.noise_shot;
  const V3 t_left = -(pose.R * pose.centre);
  Scene left = Transform(world.scene, pose.R, t_left);
  left.light = {0.5 * B, -0.02, 0};
  Scene right = Transform(world.scene, pose.R, t_left - V3{B, 0, 0});
  right.light = {-0.5 * B, -0.02, 0};
  const int n = static_cast<int>(model.fruitlets.size());
  sp.noise_seed = cap_seed ^ 0x1;
  RenderResult L = Render(left, K, sp, n);
  sp.noise_seed = cap_seed ^ 0x2;
  RenderResult R = Render(right, K, sp, n);

  Capture c;
  c.cluster_id = ClusterName(cluster);
  c.tag_id = model.tag_id;
  c.date = date;
  c.source = CaptureSource::kSynthetic;
  c.camera = cam;
  c.left = L.image;
  c.right = R.image;
  c.gt_disparity.create(K.height, K.width);
  const float fB = static_cast<float>(K.f * B);
  for (int y = 0; y < K.height; ++y) {
    const float* z = L.depth.ptr<float>(y);
    float* d = c.gt_disparity.ptr<float>(y);
    for (int x = 0; x < K.width; ++x) d[x] = fB / z[x];
  }
  Detections det = SimulateDetector(L.object, L.unoccluded, p, rng);
  c.masks = std::move(det.masks);
  Labels labels;
  labels.detection_fruitlet = det.mask_fruitlet;
  labels.gt_disparity = "gt_disparity.pfm";
  labels.growth_day = day;
  for (int k = 0; k < n; ++k) {
    const FruitletState& s = world.fruitlets[k];
    FruitletTruth t;
    t.fruitlet_id = k;
    const V3 pc = pose.R * (s.centre - pose.centre);
    t.centre_m = {pc.x, pc.y, pc.z};
    t.diameter_mm = s.diameter_mm;
    t.semi_axes_m = {s.semi.x, s.semi.y, s.semi.z};
    const M3 rc = pose.R * s.rot;
    for (int i = 0; i < 9; ++i) t.rotation.val[i] = rc.m[i];
    t.present = s.present;
    t.drops = model.fruitlets[k].drops;
    t.visible_pixels = det.visible[k];
    t.unoccluded_pixels = s.present ? L.unoccluded[k] : 0;
    t.detected = det.detected[k];
    for (const auto& [centre, semi] : s.lobes) {
      const V3 lc = pose.R * (centre - pose.centre);
      t.lobes.push_back({{lc.x, lc.y, lc.z}, {semi.x, semi.y, semi.z}});
    }
    labels.fruitlets.push_back(t);
  }
  c.labels = std::move(labels);
  if (p.write_disparity) c.disparity = SimulateStereo(c.gt_disparity, p, cap_seed ^ 0x3);
  return c;
}

Result<SynthSummary> GenerateDataset(const SynthParams& p, const std::string& out_dir, int threads,
                                     const std::function<void(int, int)>& progress) {
  POMONA_TRY(ValidateParams(p));
  POMONA_ASSIGN(synth::Plan plan, synth::MakePlan(p));
  POMONA_ASSIGN(RigCatalog rigs, LoadRigs(p));
  fs::path target = fs::path(out_dir);
  if (target.filename().empty()) target = target.parent_path();
  const std::string tmp = TempSibling(target.string());
  std::error_code ec;
  fs::create_directories(tmp, ec);
  if (ec) return Fail(tmp + ": cannot create folder: " + ec.message());

  const int total = static_cast<int>(plan.captures.size());
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  std::string first_error;
  auto worker = [&]() {
    for (;;) {
      const int i = next++;
      if (i >= total) return;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (!first_error.empty()) return;
      }
      const auto& pc = plan.captures[i];
      auto cap = SynthesizeCapture(p, rigs, pc.cluster, pc.session, pc.day, pc.shot, pc.date);
      Status st = cap.ok() ? cap->Save((fs::path(tmp) / pc.name).string(), p.png_compression) : Status(Fail(cap.error()));
      std::lock_guard<std::mutex> lock(mu);
      if (!st.ok() && first_error.empty()) first_error = st.error();
      const int d = ++done;
      if (progress) progress(d, total);
    }
  };
  threads = std::max(1, threads);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  auto finish = [&]() -> Status {
    if (!first_error.empty()) return Fail(first_error);
    POMONA_TRY(WritePairs((fs::path(tmp) / "pairs.json").string(), plan.pairs));
    POMONA_TRY(WriteFileAtomic((fs::path(tmp) / "synth_params.json").string(), ParamsToJson(p) + "\n"));
    if (fs::exists(target)) fs::remove_all(target, ec);
    fs::rename(tmp, target, ec);
    if (ec) return Fail(target.string() + ": cannot rename the finished dataset into place: " + ec.message());
    return {};
  };
  if (Status s = finish(); !s.ok()) {
    fs::remove_all(tmp, ec);
    return Fail(s.error());
  }
  SynthSummary sum;
  sum.clusters = p.clusters;
  sum.captures = total;
  sum.pairs = static_cast<int>(plan.pairs.size());
  sum.rig = rigs.source;
  return sum;
}

}  // namespace pomona
