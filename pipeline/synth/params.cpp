#include "pipeline/synth/params.h"

#include <nlohmann/json.hpp>

#include "pipeline/capture/json_util.h"

namespace pomona {
namespace {

// Every scalar/vector field once; `schedules` is handled by hand.
#define POMONA_SYNTH_FIELDS(X)                                                                                    \
  X(clusters) X(seed) X(shots_per_session_weights) X(season_starts) X(split_train) X(split_val)                   \
  X(rig) X(camera_info_dir) X(width) X(height) X(f_px) X(cx_px) X(cy_px) X(baseline_m) X(cam_dist_min) X(cam_dist_max)  \
  X(fruitlets_weights) X(branch_radius_min) X(branch_radius_max) X(bud_radius) X(pedicel_length_mm)               \
  X(pedicel_length_sd_mm) X(pedicel_radius_mm) X(pedicel_spread_deg) X(pedicel_droop) X(king_pedicel_scale)       \
  X(leaves_min) X(leaves_max) X(leaf_length_min) X(leaf_length_max) X(leaf_width_ratio) X(leaf_curl) X(tag_size)  \
  X(tag_offset_min) X(tag_offset_max) X(background_dist_min) X(background_dist_max) X(background_leaves)          \
  X(diameter_start_mm) X(diameter_start_sd_mm) X(diameter_start_min_mm) X(diameter_start_max_mm)                  \
  X(growth_rate_mm_per_day) X(growth_rate_sd) X(growth_decay_per_day) X(elongation_min)             \
  X(elongation_max) X(elongation_change_per_day) X(asymmetry_max) X(lobes_max) X(lobe_size_min) X(lobe_size_max) X(lobe_protrude_max) X(drop_fraction) X(drop_rate_factor)            \
  X(drop_stop_day_max) X(drop_fall_after_min) X(drop_fall_after_max) X(pedicel_growth_mm_per_day)                 \
  X(flash_ref_dist) X(exposure) X(ambient) X(specular) X(shininess) X(noise_sd) X(noise_shot) X(png_compression)  \
  X(view_elevation_mean_deg) X(view_elevation_sd_deg) X(view_azimuth_change_sd_deg)                               \
  X(view_elevation_change_sd_deg) X(view_roll_sd_deg) X(shot_jitter_deg) X(aim_jitter)                            \
  X(pedicel_bend_deg_per_sqrt_day) X(cluster_rotation_deg_per_sqrt_day) X(leaf_motion_deg_per_sqrt_day)           \
  X(leaf_front_prob) X(tag_swing_deg) X(miss_prob) X(miss_visible_fraction) X(min_mask_pixels)                    \
  X(mask_dilate_max_px) X(mask_erode_max_px) X(false_detection_prob) X(write_disparity) X(stereo_noise_px)        \
  X(stereo_lowfreq_px) X(stereo_edge_blur_px) X(stereo_invalid_fraction)

}  // namespace

std::string ParamsToJson(const SynthParams& p) {
  nlohmann::ordered_json j;
#define X(name) j[#name] = p.name;
  POMONA_SYNTH_FIELDS(X)
#undef X
  auto sch = nlohmann::ordered_json::array();
  for (const auto& s : p.schedules) sch.push_back({{"days", s.days}, {"weight", s.weight}});
  j["schedules"] = sch;
  return j.dump(2);
}

Result<SynthParams> ParamsFromJson(const std::string& text, const std::string& origin, SynthParams p) {
  auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Fail(origin + ": not a JSON object of synth parameters");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    bool known = false;
    try {
#define X(name)                                      \
  if (key == #name) {                                \
    p.name = JsonGet<decltype(p.name)>(it.value());  \
    known = true;                                    \
  }
      POMONA_SYNTH_FIELDS(X)
#undef X
      if (key == "schedules") {
        p.schedules.clear();
        for (const auto& s : it.value()) p.schedules.push_back({JsonGet<std::vector<int>>(s.at("days")), s.at("weight").get<double>()});
        known = true;
      }
    } catch (const nlohmann::json::exception&) {
      return Fail(origin + ": parameter '" + key + "' has the wrong type");
    }
    if (!known) return Fail(origin + ": unknown parameter '" + key + "'");
  }
  return p;
}

Status ValidateParams(const SynthParams& p) {
  auto prob = [](double v) { return v >= 0 && v <= 1; };
  if (p.clusters < 1) return Fail("clusters must be >= 1");
  if (p.schedules.empty()) return Fail("schedules must not be empty");
  for (const auto& s : p.schedules) {
    if (s.days.empty() || s.weight < 0) return Fail("every schedule needs days and a weight >= 0");
    for (size_t i = 1; i < s.days.size(); ++i)
      if (s.days[i] <= s.days[i - 1]) return Fail("schedule days must increase");
  }
  if (p.shots_per_session_weights.empty() || p.fruitlets_weights.size() != 6)
    return Fail("shots_per_session_weights must be non-empty and fruitlets_weights must have 6 entries (3..8)");
  if (p.season_starts.empty()) return Fail("season_starts must not be empty");
  if (!prob(p.split_train) || !prob(p.split_val) || p.split_train + p.split_val > 1) return Fail("split fractions must be in [0,1] and sum <= 1");
  if (p.rig != "handheld" && p.rig != "custom") return Fail("rig must be \"handheld\" or \"custom\", got \"" + p.rig + "\"");
  if (p.width < 16 || p.height < 16 || p.f_px <= 0 || p.baseline_m <= 0) return Fail("camera size, focal length and baseline must be positive");
  if (p.cam_dist_min <= 0 || p.cam_dist_min > p.cam_dist_max) return Fail("need 0 < cam_dist_min <= cam_dist_max");
  if (p.leaves_min < 0 || p.leaves_min > p.leaves_max) return Fail("need 0 <= leaves_min <= leaves_max");
  if (p.leaf_length_min <= 0 || p.leaf_length_min > p.leaf_length_max) return Fail("need 0 < leaf_length_min <= leaf_length_max");
  if (p.diameter_start_min_mm <= 0 || p.diameter_start_min_mm > p.diameter_start_max_mm) return Fail("bad diameter_start range");
  if (p.drop_fall_after_min > p.drop_fall_after_max) return Fail("need drop_fall_after_min <= drop_fall_after_max");
  for (double v : {p.drop_fraction, p.leaf_front_prob, p.miss_prob, p.false_detection_prob, p.stereo_invalid_fraction})
    if (!prob(v)) return Fail("probabilities must be in [0, 1]");
  if (p.png_compression < 0 || p.png_compression > 9) return Fail("png_compression must be 0..9");
  if (p.mask_dilate_max_px < 0 || p.mask_erode_max_px < 0 || p.min_mask_pixels < 0) return Fail("mask parameters must be >= 0");
  return {};
}

}  // namespace pomona
