#include "pipeline/synth/orchard.h"

#include <algorithm>
#include <cmath>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

namespace pomona::synth {
namespace {

const V3 kUp{0, 0, 1};

V3 FromAzEl(double az, double el) { return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)}; }

// Accumulated random rotation after `days` daily steps of sd `deg_per_sqrt_day` per axis.
M3 RandomWalkRotation(uint64_t seed, int days, double deg_per_sqrt_day) {
  Rng r(seed);
  V3 w;
  for (int i = 0; i < days; ++i) w += V3{r.Normal(), r.Normal(), r.Normal()} * (deg_per_sqrt_day * kDeg);
  const double a = Norm(w);
  return a > 1e-12 ? AxisAngle(w, a) : M3{};
}

// The tag36h11 pattern of `id` from the AprilTag library's own code table, plus a white margin.
std::vector<uint8_t> TagCells(int id, int* cells) {
  apriltag_family_t* tf = tag36h11_create();
  image_u8_t* im = apriltag_to_image(tf, id % static_cast<int>(tf->ncodes));
  const int n = im->width + 2;
  std::vector<uint8_t> white(n * n, 1);
  for (int y = 0; y < im->height; ++y)
    for (int x = 0; x < im->width; ++x) white[(y + 1) * n + x + 1] = im->buf[y * im->stride + x] > 127;
  image_u8_destroy(im);
  tag36h11_destroy(tf);
  *cells = n;
  return white;
}

Material Mat(V3 a, V3 b, double spec, double shin, int pattern, uint32_t seed, double scale = 1) {
  Material m;
  m.albedo = a, m.albedo2 = b, m.specular = spec, m.shininess = shin, m.pattern = pattern, m.seed = seed;
  m.texture_scale = scale;
  return m;
}

V3 Lerp(const V3& a, const V3& b, double t) { return a + (b - a) * t; }

Leaf MakeLeafPrim(const V3& base, const V3& dir, const V3& normal_hint, double length, double half_width, double curl,
                  double fold, const Material& m) {
  Leaf l;
  const V3 u = Normalize(dir);
  V3 n = Normalize(normal_hint - u * Dot(normal_hint, u));
  const V3 v = Cross(n, u);
  l.origin = base;
  l.frame = M3::FromCols(u, v, n);
  l.length = length, l.half_width = half_width, l.curl = curl, l.fold = fold;
  l.mat = m;
  return l;
}

}  // namespace

ClusterModel MakeCluster(const SynthParams& p, int index) {
  ClusterModel c;
  c.index = index;
  c.tag_id = index % 587;  // tag36h11 has 587 codes; cluster_id stays unique beyond that
  c.seed = HashCombine(p.seed, 0x1000 + index);
  Rng r(c.seed, 1);
  c.tex_seed = static_cast<uint32_t>(r.Next());
  c.view_az = r.Uniform(0, 360) * kDeg;
  c.view_el = r.Normal(p.view_elevation_mean_deg, p.view_elevation_sd_deg) * kDeg;
  const V3 view = FromAzEl(c.view_az, c.view_el);
  const V3 side = Normalize(Cross(kUp, FromAzEl(c.view_az, 0)));  // horizontal, perpendicular to the view

  // Branch roughly horizontal, running across the view; the spur rises from its top.
  c.branch_radius = r.Uniform(p.branch_radius_min, p.branch_radius_max);
  const double baz = c.view_az + 90 * kDeg + r.Normal(0, 25) * kDeg;
  c.branch_dir = Normalize(FromAzEl(baz, r.Normal(0, 12) * kDeg));
  c.branch_sag = r.Normal(0, 0.3);
  c.spur_up = Normalize(kUp + V3{r.Normal(0, 0.3), r.Normal(0, 0.3), 0});
  c.bud = {0, 0, 0};
  c.branch_point = c.bud - c.spur_up * (c.branch_radius + r.Uniform(0.004, 0.012));

  const int n = 3 + r.Choice(p.fruitlets_weights);
  const double phase = r.Uniform(0, 2 * M_PI);
  const V3 e1 = AnyPerp(c.spur_up), e2 = Cross(c.spur_up, e1);
  // Variety look per cluster: how much blush, how yellow the young fruit.
  const double blush_amount = r.Uniform(0.0, 0.8);
  for (int k = 0; k < n; ++k) {
    FruitletTraits f;
    f.d0_mm = std::clamp(r.Normal(p.diameter_start_mm, p.diameter_start_sd_mm), p.diameter_start_min_mm, p.diameter_start_max_mm);
    f.rate = std::max(0.2, r.Normal(p.growth_rate_mm_per_day, p.growth_rate_sd));
    f.elong0 = r.Uniform(p.elongation_min, p.elongation_max);
    f.elong_rate = r.Normal(0, p.elongation_change_per_day);
    f.asym = r.Uniform(0, p.asymmetry_max);
    f.phase = r.Uniform(0, 2 * M_PI);
    f.drops = k > 0 && r.Bernoulli(p.drop_fraction);  // the king fruit persists
    if (f.drops) {
      f.rate *= p.drop_rate_factor;
      f.stop_day = r.Uniform(0, p.drop_stop_day_max);
      f.fall_day = f.stop_day + r.Uniform(p.drop_fall_after_min, p.drop_fall_after_max);
    }
    // King in the middle, laterals around it on a cone.
    const double tilt = k == 0 ? r.Uniform(0, 12) * kDeg : p.pedicel_spread_deg * r.Uniform(0.6, 1.1) * kDeg;
    const double az = phase + 2 * M_PI * (k - 1) / std::max(1, n - 1) + r.Normal(0, 0.25);
    f.dir = Normalize(c.spur_up * std::cos(tilt) + (e1 * std::cos(az) + e2 * std::sin(az)) * std::sin(tilt));
    f.length = std::max(0.006, r.Normal(p.pedicel_length_mm, p.pedicel_length_sd_mm) * 1e-3) * (k == 0 ? p.king_pedicel_scale : 1.0);
    const double yl = r.Uniform(-0.04, 0.04);
    f.young = V3{0.40 + yl, 0.52, 0.15} * r.Uniform(0.9, 1.1);
    f.mature = V3{0.26 + yl, 0.50, 0.12} * r.Uniform(0.9, 1.1);
    f.blush = Lerp(f.mature, V3{0.55, 0.22, 0.10}, blush_amount * r.Uniform(0.5, 1.0));
    f.walk_seed = r.Next();
    f.tex_seed = static_cast<uint32_t>(r.Next());
    // Lobes from their own stream, so adding them leaves every other draw of the cluster as it was.
    Rng lr(HashCombine(c.seed, 0x10be), static_cast<uint64_t>(k));
    const int n_lobes = p.lobes_max > 0 ? lr.Int(0, p.lobes_max) : 0;
    for (int i = 0; i < n_lobes; ++i) {
      const double a = lr.Uniform(0, 2 * M_PI);
      f.lobes.push_back({Normalize(V3{std::cos(a), std::sin(a), lr.Uniform(-0.6, 0.6)}),
                         lr.Uniform(p.lobe_size_min, p.lobe_size_max), lr.Uniform(0.3, 1.0) * p.lobe_protrude_max});
    }
    c.fruitlets.push_back(f);
  }

  // The tag hangs beside the cluster, on the left or right of the nominal view.
  const double sgn = r.Bernoulli(0.5) ? 1 : -1;
  const double tag_az = std::atan2(side.y * sgn, side.x * sgn);
  // It hangs on a string below the branch, a little in front of it, so the branch rarely hides it.
  const double card_half = 0.5 * 12 * p.tag_size / 8.0;
  c.tag_centre = c.bud + side * (sgn * r.Uniform(p.tag_offset_min, p.tag_offset_max)) + FromAzEl(c.view_az, 0) * (c.branch_radius + 0.02);
  const double along = Dot(c.tag_centre - c.branch_point, c.branch_dir);
  c.tag_centre.z = (c.branch_point + c.branch_dir * along).z - c.branch_radius - card_half - r.Uniform(0.012, 0.025);
  int cells = 0;
  c.tag_white = TagCells(c.tag_id, &cells);

  const int nl = r.Int(p.leaves_min, p.leaves_max);
  for (int i = 0; i < nl; ++i) {
    LeafTraits l;
    // Front leaves hang down beside the line of sight (partial occlusion); the others point
    // away from the camera. None crosses the tag.
    const bool front = r.Bernoulli(p.leaf_front_prob);
    double az = 0, el = 0;
    for (int tries = 0; tries < 12; ++tries) {
      if (front) {
        az = c.view_az - sgn * r.Uniform(15, 55) * kDeg;  // on the side away from the tag
        el = r.Uniform(-40, 5) * kDeg;
      } else {
        az = c.view_az + M_PI + r.Uniform(-115, 115) * kDeg;
        el = r.Uniform(-15, 45) * kDeg;
      }
      if (std::fabs(std::remainder(az - tag_az, 2 * M_PI)) > 50 * kDeg) break;
    }
    l.dir = FromAzEl(az, el);
    l.normal = Normalize(kUp + V3{r.Normal(0, 0.3), r.Normal(0, 0.3), 0});
    l.length = r.Uniform(p.leaf_length_min, p.leaf_length_max);
    l.half_width = 0.5 * l.length * p.leaf_width_ratio * r.Uniform(0.8, 1.15);
    l.curl = -p.leaf_curl * r.Uniform(0.4, 1.6);
    l.fold = r.Uniform(4, 20);
    l.petiole = r.Uniform(0.006, 0.015);
    l.colour = V3{0.06, 0.17, 0.035} * r.Uniform(0.8, 1.25);
    l.walk_seed = r.Next();
    l.tex_seed = static_cast<uint32_t>(r.Next());
    c.leaves.push_back(l);
  }

  c.background_dist = r.Uniform(p.background_dist_min, p.background_dist_max);
  for (int i = 0; i < p.background_leaves; ++i) {
    const V3 base = -view * r.Uniform(0.15, 0.5) + side * r.Uniform(-0.2, 0.2) + kUp * r.Uniform(-0.15, 0.15);
    const double len = r.Uniform(p.leaf_length_min, p.leaf_length_max);
    const Material m = Mat(V3{0.05, 0.15, 0.03} * r.Uniform(0.7, 1.3), {0.1, 0.25, 0.06}, 0.1, 20, 2,
                           static_cast<uint32_t>(r.Next()));
    c.background_leaves.push_back(MakeLeafPrim(base, FromAzEl(r.Uniform(0, 2 * M_PI), r.Uniform(-0.6, 0.6)),
                                               Normalize(view + V3{r.Normal(0, 0.5), r.Normal(0, 0.5), r.Normal(0, 0.5)}),
                                               len, 0.5 * len * p.leaf_width_ratio, -p.leaf_curl, 10, m));
  }
  return c;
}

WorldState BuildWorld(const ClusterModel& c, const SynthParams& p, int day, int session) {
  WorldState w;
  Scene& s = w.scene;
  const M3 twist = RandomWalkRotation(HashCombine(c.seed, 77), day, p.cluster_rotation_deg_per_sqrt_day);

  // Branch: a gently sagging chain of capsules; spur and bud knob on top.
  const Material bark = Mat({0.15, 0.10, 0.07}, {0.30, 0.24, 0.18}, 0.05, 10, 3, c.tex_seed + 1);
  const int segs = 16;
  V3 prev;
  for (int i = 0; i <= segs; ++i) {
    const double s_ = -0.4 + 0.8 * i / segs;
    const V3 q = c.branch_point + c.branch_dir * s_ + kUp * (c.branch_sag * s_ * s_ * 0.2);
    if (i) s.capsules.push_back({prev, q, c.branch_radius * (1 - 0.15 * s_), kBranch, bark});
    prev = q;
  }
  s.capsules.push_back({c.branch_point, c.bud, 0.0025, kBranch, bark});
  Ellipsoid bud;
  bud.centre = c.bud;
  bud.rot = twist;
  bud.semi = {p.bud_radius, p.bud_radius, p.bud_radius * 0.8};
  bud.object = kBud;
  bud.mat = Mat({0.22, 0.20, 0.08}, {0.30, 0.28, 0.10}, 0.05, 10, 0, c.tex_seed + 2, 0.5);
  s.ellipsoids.push_back(bud);

  // Fruitlets on their pedicels.
  const Material pedicel_mat = Mat({0.20, 0.30, 0.08}, {0.2, 0.3, 0.1}, 0.1, 20, 0, c.tex_seed + 3, 3);
  V3 sum;
  int present = 0;
  for (size_t k = 0; k < c.fruitlets.size(); ++k) {
    const FruitletTraits& f = c.fruitlets[k];
    FruitletState st;
    const double t_grow = std::min<double>(day, f.stop_day);
    const double kdec = p.growth_decay_per_day;
    st.diameter_mm = f.d0_mm + f.rate * (kdec > 0 ? (1 - std::exp(-kdec * t_grow)) / kdec : t_grow);
    st.present = day < f.fall_day;
    const double d = st.diameter_mm * 1e-3;
    const double elong = std::clamp(f.elong0 + f.elong_rate * day, 0.0, 0.3);
    st.semi = {0.5 * d * (1 + f.asym), 0.5 * d * (1 - f.asym), 0.5 * d * (1 + elong)};
    // Pedicel: bent by a daily random walk, drooping more as the fruit gets heavier.
    const M3 bend = RandomWalkRotation(f.walk_seed, day, p.pedicel_bend_deg_per_sqrt_day);
    const V3 dir = twist * (bend * f.dir);
    const double len = f.length + p.pedicel_growth_mm_per_day * 1e-3 * day;
    const double droop = p.pedicel_droop * (st.diameter_mm / 8.0);
    const V3 dir2 = Normalize(dir - kUp * droop);
    const V3 p0 = c.bud + twist * (c.spur_up * (p.bud_radius * 0.6));
    const V3 p1 = p0 + dir * (0.55 * len), p2 = p1 + dir2 * (0.45 * len);
    st.centre = p2 + dir2 * (st.semi.z * 0.8);
    const V3 ax = AnyPerp(dir2);
    const M3 spin = AxisAngle(dir2, f.phase);
    st.rot = M3::FromCols(spin * ax, spin * Cross(dir2, ax), dir2);
    for (const Lobe& lb : f.lobes) {
      // Body radius along the lobe's direction; the lobe is the body scaled by `size`.
      const V3 u = lb.dir;
      const double r_along = 1.0 / std::sqrt(u.x * u.x / (st.semi.x * st.semi.x) + u.y * u.y / (st.semi.y * st.semi.y) +
                                             u.z * u.z / (st.semi.z * st.semi.z));
      st.lobes.push_back({st.centre + st.rot * (u * (r_along * (1 - lb.size + lb.protrude))), st.semi * lb.size});
    }
    w.fruitlets.push_back(st);
    if (!st.present) continue;
    sum += st.centre;
    ++present;
    V3 q_prev = p0;
    for (int i = 1; i <= 5; ++i) {
      const double u = i / 5.0;
      const V3 q = p0 * ((1 - u) * (1 - u)) + p1 * (2 * u * (1 - u)) + p2 * (u * u);
      s.capsules.push_back({q_prev, q, p.pedicel_radius_mm * 1e-3 * (1 - 0.2 * u), kPedicel, pedicel_mat});
      q_prev = q;
    }
    // Colour: yellow-green when small, greener and blushing when larger, yellowing once stopped.
    const double g = std::clamp((st.diameter_mm - 5.0) / 7.0, 0.0, 1.0);
    V3 base = Lerp(f.young, f.mature, g);
    if (f.drops && day > f.stop_day) base = Lerp(base, V3{0.50, 0.50, 0.20}, std::min(1.0, 0.2 * (day - f.stop_day)));
    Ellipsoid e;
    e.centre = st.centre, e.rot = st.rot, e.semi = st.semi, e.object = kFruitletBase + static_cast<int>(k);
    e.mat = Mat(base, Lerp(base, f.blush, 0.3 + 0.7 * g), p.specular * (0.5 + 0.5 * g), p.shininess, 1, f.tex_seed);
    s.ellipsoids.push_back(e);
    for (const auto& [centre, semi] : st.lobes) {
      Ellipsoid l = e;
      l.centre = centre, l.semi = semi;
      s.ellipsoids.push_back(l);
    }
  }
  w.centroid = present ? sum * (1.0 / present) : c.bud + c.spur_up * 0.015;

  // Spur leaves from the bud.
  for (const LeafTraits& l : c.leaves) {
    const M3 move = twist * RandomWalkRotation(l.walk_seed, day, p.leaf_motion_deg_per_sqrt_day);
    const V3 dir = move * l.dir;
    const double grow = 1 + 0.01 * day;
    const Material m = Mat(l.colour, l.colour * 1.8, 0.15, 25, 2, l.tex_seed);
    const V3 base = c.bud + dir * l.petiole;
    s.capsules.push_back({c.bud, base, 0.0008, kPedicel, pedicel_mat});
    s.leaves.push_back(MakeLeafPrim(base, dir, move * l.normal, l.length * grow, l.half_width * grow, l.curl, l.fold, m));
  }
  for (const Leaf& l : c.background_leaves) s.leaves.push_back(l);

  // The tag card swings on its string from session to session.
  Rng tr(HashCombine(c.seed, 0x7a9), static_cast<uint64_t>(session));
  const double swing = tr.Normal(0, p.tag_swing_deg) * kDeg;
  const V3 n = Normalize(FromAzEl(c.view_az + swing, tr.Normal(0, 5) * kDeg));
  TagCard tag;
  tag.cells = static_cast<int>(std::lround(std::sqrt(static_cast<double>(c.tag_white.size()))));
  tag.cell = p.tag_size / 8.0;  // tag36h11: the black border square is 8 cells wide
  tag.white = c.tag_white;
  const V3 tx = Normalize(Cross(-n, kUp)), ty = Cross(-n, tx);  // reads unmirrored from the front
  tag.frame = M3::FromCols(tx, ty, n);
  tag.centre = c.tag_centre;
  s.tags.push_back(tag);
  w.tag_centre = tag.centre, w.tag_normal = n, w.tag_half = 0.5 * tag.cells * tag.cell;
  const V3 top = tag.centre - ty * w.tag_half;
  const V3 string_end = c.branch_point + c.branch_dir * Dot(top - c.branch_point, c.branch_dir);
  s.capsules.push_back({top, string_end, 0.0004, kBranch, Mat({0.5, 0.5, 0.45}, {0.5, 0.5, 0.45}, 0.05, 8, 0, 1)});

  // Dark foliage wall far behind the cluster.
  const V3 view = FromAzEl(c.view_az, c.view_el);
  s.background.point = w.centroid - view * c.background_dist;
  s.background.normal = view;
  s.background.mat = Mat({0.05, 0.09, 0.04}, {0.05, 0.09, 0.04}, 0, 1, 0, c.tex_seed + 4, 0.5);
  return w;
}

CameraPose ChooseCamera(const ClusterModel& c, const WorldState& w, const SynthParams& p, const Intrinsics& K,
                        int session, int shot) {
  Rng rs(HashCombine(c.seed, 0xca3), static_cast<uint64_t>(session));
  const double az_s = c.view_az + rs.Normal(0, p.view_azimuth_change_sd_deg) * kDeg;
  const double el_s = c.view_el + rs.Normal(0, p.view_elevation_change_sd_deg) * kDeg;
  const double roll_s = rs.Normal(0, p.view_roll_sd_deg) * kDeg;
  Rng r(HashCombine(c.seed, 0xca4), static_cast<uint64_t>(session) * 64 + shot);
  CameraPose pose, best_pose;
  int best_bad = 1 << 30;
  Scene occluders = w.scene;  // the tag's own card and the far wall never hide it
  occluders.tags.clear();
  const V3 tx = w.scene.tags[0].frame.Col(0), ty = w.scene.tags[0].frame.Col(1);
  const double black = w.tag_half * 8.0 / 12.0;  // half-width of the black border square
  for (int attempt = 0; attempt < 60 && best_bad > 0; ++attempt) {
    // First this session's view with jitter; then tighter; at last the cluster's nominal view,
    // from which the tag was hung to be seen.
    const double relax = attempt < 30 ? 1.0 : 0.3;
    const bool nominal = attempt >= 45;
    const double az = (nominal ? c.view_az : az_s) + r.Normal(0, p.shot_jitter_deg) * kDeg * relax;
    const double el = std::clamp((nominal ? c.view_el : el_s) + r.Normal(0, p.shot_jitter_deg) * kDeg * relax, -60 * kDeg, 75 * kDeg);
    const double roll = (nominal ? 0.0 : roll_s * relax) + r.Normal(0, 2) * kDeg;
    const double dist = attempt < 30 ? r.Uniform(p.cam_dist_min, p.cam_dist_max) : p.cam_dist_max;
    const V3 aim = w.centroid + (w.tag_centre - w.centroid) * 0.35 +
                   V3{r.Normal(), r.Normal(), r.Normal()} * (p.aim_jitter * relax);
    const V3 back = FromAzEl(az, el);
    const V3 centre = aim + back * dist;
    const V3 fwd = -back;
    V3 x = Normalize(Cross(fwd, kUp));
    V3 y = Cross(fwd, x);
    const M3 roll_m = AxisAngle(fwd, roll);
    x = roll_m * x, y = roll_m * y;
    M3 R;
    R.m[0] = x.x, R.m[1] = x.y, R.m[2] = x.z;
    R.m[3] = y.x, R.m[4] = y.y, R.m[5] = y.z;
    R.m[6] = fwd.x, R.m[7] = fwd.y, R.m[8] = fwd.z;
    pose = {R, centre, dist};
    // The picker frames every fruitlet and the tag, readable: not too oblique, nothing in front.
    auto inside = [&](const V3& q, double margin) {
      const V3 pc = R * (q - centre);
      if (pc.z <= 0.05) return false;
      const double u = K.cx + K.f * pc.x / pc.z, v = K.cy + K.f * pc.y / pc.z;
      return u > margin && v > margin && u < K.width - margin && v < K.height - margin;
    };
    int bad = Dot(Normalize(centre - w.tag_centre), w.tag_normal) > std::cos(50 * kDeg) ? 0 : 100;
    for (const auto& f : w.fruitlets)
      if (f.present && !inside(f.centre, 40)) bad += 10;
    const Scene local = Transform(occluders, M3{}, -centre);
    for (int i = -2; i <= 2; ++i)
      for (int j = -2; j <= 2; ++j) {
        const V3 q = w.tag_centre + (tx * i + ty * j) * (black * 0.55);
        if (!inside(q, 12)) bad += 10;
        else if (CastRay(local, q - centre) < 0.999) bad += 1;
      }
    if (bad < best_bad) best_bad = bad, best_pose = pose;
  }
  pose = best_pose;
  return pose;
}

}  // namespace pomona::synth
