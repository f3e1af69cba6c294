// Every quantity of the synthetic orchard, with its default and unit. Lengths in metres unless
// the name says mm; angles in degrees; rates per day. `pomona synth --params FILE.json`
// overrides any subset by field name (see ParamsToJson for the full list).
// The difficulty knobs are grouped under "difficulty" below: viewpoint change, drift,
// occlusion, detector, stereo noise. Their defaults are calibrated so that ICP-Assoc scores
// mean per-pair F1 within the paper's 89.5 +- 3 on the test split (README "Calibration";
// tests/pipeline/calibration_test.cpp keeps a small-dataset check).
#pragma once
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

struct SessionTemplate {
  std::vector<int> days;  // capture days of one cluster, relative to the season's first session
  double weight = 1;      // relative frequency among clusters
};

struct SynthParams {
  // --- dataset size and schedule ---
  int clusters = 166;               // 166 clusters ~ 1350 captures, ~4000+ cross-day pairs
  uint64_t seed = 1;
  // Capture-day patterns; weights fitted so cross-day pair gaps 1,2,3,4,5,7 come out about
  // 19/38/18/11/8/6 % (no 6-day gap, as in the paper's three seasons).
  std::vector<SessionTemplate> schedules = {
      {{0, 2, 4}, 0.209},    {{0, 1, 3}, 0.114},    {{0, 2, 5, 7}, 0.095},    {{0, 2, 4, 7}, 0.157},
      {{0, 2, 3}, 0.155},    {{0, 1, 2, 4}, 0.008}, {{0, 2, 3, 5}, 0.017},    {{0, 1, 2, 3}, 0.093},
      {{0, 2, 3, 4}, 0.128}, {{0, 1, 2, 3, 5}, 0.013}, {{0, 2, 3, 5, 7}, 0.010}};
  // Shots per cluster per session (hand-held: the picker takes one to three views).
  std::vector<double> shots_per_session_weights = {0.15, 0.40, 0.45};  // P(1), P(2), P(3)
  // Seasons: each cluster belongs to one; dates are season start + day.
  std::vector<std::string> season_starts = {"2021-05-18", "2022-05-21", "2023-05-18"};
  double split_train = 0.6, split_val = 0.2;  // by cluster; the rest is test

  // --- camera ---
  // "handheld": the paper's hand-held rig, its calibration for the nearest date (built in, see
  // handheld_rig.h); "custom": one rig from width..baseline_m below (tests use a small one).
  std::string rig = "handheld";
  // A folder with handheld/YYYY_MM_DD.yml files overrides the built-in rig ("" = none); only
  // `pomona synth --camera-info DIR` sets it, so no file outside the project is read unasked.
  std::string camera_info_dir = "";
  int width = 1440, height = 1080;   // custom rig; defaults = handheld/2023_05_18
  double f_px = 1701.101889540118, cx_px = 728.7559661865234, cy_px = 488.5225448608398;
  double baseline_m = 0.05981667367573544;  // -P[3]/P[0] of that file
  double cam_dist_min = 0.15, cam_dist_max = 0.35;  // hand-held distance to the cluster

  // --- cluster geometry ---
  std::vector<double> fruitlets_weights = {0.08, 0.15, 0.25, 0.27, 0.15, 0.10};  // P(3..8), mean ~5.56
  double branch_radius_min = 0.004, branch_radius_max = 0.008;
  double bud_radius = 0.004;                    // spur/bud knob the pedicels start from
  double pedicel_length_mm = 18, pedicel_length_sd_mm = 4;
  double pedicel_radius_mm = 0.7;
  double pedicel_spread_deg = 38;               // cone half-angle of pedicel directions around "up"
  double pedicel_droop = 0.35;                  // how much the pedicel end sags (fraction of length)
  double king_pedicel_scale = 0.8;              // the king (first) fruitlet sits on a shorter pedicel
  int leaves_min = 4, leaves_max = 8;           // spur leaves around the cluster
  double leaf_length_min = 0.04, leaf_length_max = 0.075;
  double leaf_width_ratio = 0.45;
  double leaf_curl = 6.0;                       // midrib curvature (1/m)
  double tag_size = 0.03;                       // black-border square edge of the tag36h11 tag
  double tag_offset_min = 0.045, tag_offset_max = 0.06;  // tag centre from the cluster centre
  double background_dist_min = 1.2, background_dist_max = 3.0;  // dark foliage wall behind
  int background_leaves = 10;                   // out-of-focus leaves 0.15-0.5 m behind the cluster

  // --- growth (days since the season's first session; d in mm, equatorial) ---
  double diameter_start_mm = 5.6, diameter_start_sd_mm = 0.6;
  double diameter_start_min_mm = 4.0, diameter_start_max_mm = 7.5;
  double growth_rate_mm_per_day = 1.38, growth_rate_sd = 0.25;  // initial rate, fruitlet-specific
  double growth_decay_per_day = 0.144;   // rate decays as exp(-k t): 5.5 -> 7.9 -> 9.7 mm on days 0, 2, 4
  double elongation_min = 0.04, elongation_max = 0.14;  // polar/equatorial - 1
  double elongation_change_per_day = 0.012;             // fruit rounds off / lengthens as it grows
  double asymmetry_max = 0.04;           // equatorial semi-axes differ by up to this fraction
  // Lopsided growth: each fruitlet carries 0..lobes_max shoulder lobes (smaller copies of its
  // body pushed out through its surface), fixed for life and scaled with it, so a fruitlet's
  // shape is its own and the shape descriptor has something to recognise across days.
  int lobes_max = 2;
  double lobe_size_min = 0.45, lobe_size_max = 0.7;  // lobe semi-axes / body semi-axes
  double lobe_protrude_max = 0.2;                     // how far a lobe stands out (fraction of the body radius)
  double drop_fraction = 0.2;            // fruitlets that stop growing and fall off
  double drop_rate_factor = 0.35;        // their rate relative to their siblings'
  double drop_stop_day_max = 3;          // growth stops on a day in [0, this]
  double drop_fall_after_min = 2, drop_fall_after_max = 5;  // then falls after this many days
  double pedicel_growth_mm_per_day = 0.2;

  // --- rendering ---
  double flash_ref_dist = 0.25;          // distance at which a white Lambertian surface reads ~1
  double exposure = 0.95;
  double ambient = 0.02;
  double specular = 0.35, shininess = 40;
  double noise_sd = 2.2, noise_shot = 0.35;  // 8-bit units: sd = noise_sd + noise_shot*sqrt(value)
  int png_compression = 1;

  // ======== difficulty knobs ========
  // viewpoint: nominal view per cluster, changed every session (and a little per shot)
  double view_elevation_mean_deg = 10, view_elevation_sd_deg = 12;
  double view_azimuth_change_sd_deg = 4;       // per session, around the cluster's nominal azimuth
  double view_elevation_change_sd_deg = 3;
  double view_roll_sd_deg = 2;
  double shot_jitter_deg = 2;                   // extra change between shots of one session
  double aim_jitter = 0.008;                    // aim-point jitter (m)
  // drift: pedicels bend and the cluster moves between days
  double pedicel_bend_deg_per_sqrt_day = 2;     // random walk of each pedicel's direction
  double cluster_rotation_deg_per_sqrt_day = 0.5; // whole-spur twist (branch flex, regrowth)
  double leaf_motion_deg_per_sqrt_day = 6;
  // occlusion
  double leaf_front_prob = 0.25;                // chance a leaf hangs beside the line of sight
  double tag_swing_deg = 15;                    // tag rotation about its string per session
  // detector imperfection
  double miss_prob = 0.03;                      // missed although well visible
  double miss_visible_fraction = 0.25;          // below this visible fraction most are missed
  int min_mask_pixels = 150;                    // smaller visible areas are never detected
  int mask_dilate_max_px = 2, mask_erode_max_px = 2;  // each mask grows or shrinks up to this
  double false_detection_prob = 0.05;           // per capture: one mask on a leaf / branch / bud
  // stereo (disparity.pfm, the stand-in for RAFT-Stereo; gt_disparity.pfm stays exact)
  bool write_disparity = true;
  double stereo_noise_px = 0.15;                // white noise
  double stereo_lowfreq_px = 0.25;              // smooth error field amplitude
  double stereo_edge_blur_px = 2.0;             // blur across depth edges (flying pixels)
  double stereo_invalid_fraction = 0.01;        // random invalid speckles
};

// JSON object of every field (for documentation and for `--params` round trips).
std::string ParamsToJson(const SynthParams& p);
// Overrides fields named in the JSON text; an unknown key or a wrong type is an error.
Result<SynthParams> ParamsFromJson(const std::string& text, const std::string& origin, SynthParams base = {});
// Checks ranges (probabilities in [0,1], min <= max, ...).
Status ValidateParams(const SynthParams& p);

}  // namespace pomona
