// The synthetic orchard's world model: one fruitlet cluster (bud on a branch, fruitlets on
// pedicels, spur leaves, a tag36h11 tag on a string, dark foliage behind) and how it changes
// from day to day (growth, shape and colour change, drop, pedicel bending, cluster twist),
// plus where the hand-held camera stands for each shot. World frame: metres, z up.
#pragma once
#include <string>
#include <vector>

#include "pipeline/synth/params.h"
#include "pipeline/synth/render.h"
#include "pipeline/synth/rng.h"
#include "pipeline/synth/scene.h"

namespace pomona::synth {

// A shoulder lobe in the fruitlet's own frame (x, y equatorial, z along the pedicel).
struct Lobe {
  V3 dir;                   // unit direction from the body centre
  double size = 0.5;        // lobe semi-axes / body semi-axes
  double protrude = 0.1;    // outer point at (1 + protrude) x the body radius along dir
};

struct FruitletTraits {
  double d0_mm = 6, rate = 1.38, elong0 = 0.08, elong_rate = 0, asym = 0, phase = 0;
  bool drops = false;
  double stop_day = 1e9, fall_day = 1e9;
  V3 dir;            // pedicel start direction (world) on day 0
  double length = 0; // pedicel length (m) on day 0
  V3 young, mature, blush;
  uint64_t walk_seed = 0;
  uint32_t tex_seed = 0;
  std::vector<Lobe> lobes;
};

struct LeafTraits {
  V3 dir, normal;
  double length = 0, half_width = 0, curl = 0, fold = 0, petiole = 0;
  V3 colour;
  uint64_t walk_seed = 0;
  uint32_t tex_seed = 0;
};

struct ClusterModel {
  int index = 0;
  int tag_id = 0;
  uint64_t seed = 0;
  V3 bud, spur_up;
  V3 branch_point, branch_dir;
  double branch_radius = 0.005, branch_sag = 0;
  std::vector<FruitletTraits> fruitlets;
  std::vector<LeafTraits> leaves;
  std::vector<Leaf> background_leaves;  // fixed world geometry behind the cluster
  double view_az = 0, view_el = 0;      // nominal viewing direction (from cluster to camera)
  V3 tag_centre;                        // where the string holds the card
  std::vector<uint8_t> tag_white;       // 12 x 12 cells (tag36h11 + one white margin)
  double background_dist = 2;
  uint32_t tex_seed = 0;
};

struct FruitletState {
  bool present = true;
  V3 centre;
  M3 rot;
  V3 semi;
  double diameter_mm = 0;
  std::vector<std::pair<V3, V3>> lobes;  // (centre, semi-axes) of each lobe, body rotation
};

struct WorldState {
  Scene scene;                         // world frame, light unset
  std::vector<FruitletState> fruitlets;
  V3 centroid;                         // of the present fruitlets
  V3 tag_centre, tag_normal;
  double tag_half = 0;                 // half-width of the card
};

struct CameraPose {
  M3 R;      // world -> left camera: p_cam = R * (p - centre)
  V3 centre; // left camera centre (world)
  double distance = 0;
};

ClusterModel MakeCluster(const SynthParams& p, int index);
// The cluster on `day` (days since the season's first session); session seeds the tag swing.
WorldState BuildWorld(const ClusterModel& c, const SynthParams& p, int day, int session);
// A hand-held shot: the view wanders from the nominal one per session and a little per shot;
// the picker keeps the tag readable and the fruitlets in frame (retries a few draws).
CameraPose ChooseCamera(const ClusterModel& c, const WorldState& w, const SynthParams& p, const Intrinsics& K,
                        int session, int shot);

}  // namespace pomona::synth
