#include "pipeline/baselines/feat_assoc.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/assoc/hungarian.h"
#include "pipeline/baselines/baselines.h"
#include "pipeline/capture/image_file.h"
#include "pomona/capture.h"

namespace pomona {
namespace fs = std::filesystem;

std::string CaptureFolderOf(const ClusterCloud& cloud) {
  if (cloud.source.empty()) return "";
  const fs::path s(cloud.source);
  if (fs::exists(s / "capture.json")) return s.string();
  if (s.extension() == ".ply" && s.parent_path().filename() == "clouds") {
    const fs::path dir = s.parent_path().parent_path() / s.stem();
    if (fs::exists(dir / "capture.json")) return dir.string();
  }
  return "";
}

namespace {

// A capture's features: SIFT keypoints detected near its masks (for the two views' geometry),
// and dense SIFT descriptors on a grid inside the masks, each labelled with its mask (the votes).
struct CaptureFeatures {
  std::vector<cv::KeyPoint> keypoints, grid;
  cv::Mat descriptors, grid_descriptors;
  std::vector<int> grid_mask;
};

Result<CaptureFeatures> Features(const std::string& dir, const FeatAssocParams& p) {
  POMONA_ASSIGN(Capture c, Capture::Load(dir, /*load_images=*/false));
  if (c.IsScan()) return Fail(dir + ": a scan capture has no images; Feat-Assoc needs the left image");
  const std::string left = dir + "/left.png";
  POMONA_ASSIGN(const cv::Mat gray, ReadImage(left, ImageMode::kGray));
  CaptureFeatures f;
  if (c.masks.empty()) return f;
  cv::Mat1b region = cv::Mat1b::zeros(gray.size());
  auto sift = cv::SIFT::create(p.max_features, 3, p.contrast, 10, 1.6);
  for (const Mask& m : c.masks) {
    if (m.image != gray.size() || !m.BoxInImage())
      return Fail(dir + "/masks.json: mask " + std::to_string(m.id) + " is not the left image's size");
    cv::Mat1b in_box = region(m.bbox);
    in_box |= m.mask;
    for (int y = m.bbox.y; y < m.bbox.y + m.bbox.height; y += p.dense_step_px)
      for (int x = m.bbox.x; x < m.bbox.x + m.bbox.width; x += p.dense_step_px)
        if (m.mask(y - m.bbox.y, x - m.bbox.x)) f.grid.emplace_back(cv::Point2f(float(x), float(y)), float(p.dense_size_px)), f.grid_mask.push_back(m.id);
  }
  cv::dilate(region, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * p.margin_px + 1, 2 * p.margin_px + 1)));
  sift->detectAndCompute(gray, region, f.keypoints, f.descriptors);
  // compute() may drop keypoints too close to the border: keep the labels in step.
  std::vector<cv::KeyPoint> kept = f.grid;
  sift->compute(gray, kept, f.grid_descriptors);
  if (kept.size() != f.grid.size()) {
    std::vector<int> labels;
    size_t j = 0;
    for (const auto& k : kept) {
      while (j < f.grid.size() && (f.grid[j].pt.x != k.pt.x || f.grid[j].pt.y != k.pt.y)) ++j;
      labels.push_back(j < f.grid.size() ? f.grid_mask[j] : 0);
    }
    f.grid = kept, f.grid_mask = labels;
  }
  return f;
}

// Index pairs (i in a, j in b) that are each other's nearest neighbour, with Lowe's ratio test
// on a's side (ratio >= 1: none).
std::vector<std::pair<int, int>> MutualMatches(const cv::Mat& a, const cv::Mat& b, float ratio) {
  std::vector<std::pair<int, int>> out;
  if (a.rows < 2 || b.rows < 2) return out;
  std::vector<std::vector<cv::DMatch>> ab, ba;
  cv::BFMatcher matcher(cv::NORM_L2);
  matcher.knnMatch(a, b, ab, 2);
  matcher.knnMatch(b, a, ba, 1);
  for (const auto& m : ab) {
    if (m.size() < 2 || (ratio < 1 && !(m[0].distance < ratio * m[1].distance))) continue;
    if (ba[m[0].trainIdx].empty() || ba[m[0].trainIdx][0].trainIdx != m[0].queryIdx) continue;
    out.push_back({m[0].queryIdx, m[0].trainIdx});
  }
  return out;
}

class FeatAssociator : public Associator {
 public:
  FeatAssociator(FeatAssocParams p, int threads) : p_(p), threads_(threads) {}
  std::string name() const override { return "feat"; }

  Result<std::vector<Association>> Run(const std::vector<CloudPair>& pairs) override {
    // Features once per capture (a capture is in many pairs), then the pairs, both over threads.
    std::vector<std::string> dirs;
    std::map<const ClusterCloud*, std::string> dir_of;
    for (const auto& [a, b] : pairs)
      for (const ClusterCloud* c : {a, b}) {
        if (dir_of.count(c)) continue;
        const std::string d = CaptureFolderOf(*c);
        if (d.empty())
          return Fail((c->source.empty() ? std::string("a capture's clouds") : c->source) +
                      ": no capture folder with images beside these clouds; Feat-Assoc needs the left images");
        dir_of[c] = d;
        if (!cache_.count(d)) dirs.push_back(d);
      }
    std::sort(dirs.begin(), dirs.end());
    dirs.erase(std::unique(dirs.begin(), dirs.end()), dirs.end());
    std::vector<std::optional<Result<CaptureFeatures>>> made(dirs.size());
    ParallelFor(dirs.size(), threads_, [&](size_t i) { made[i].emplace(Features(dirs[i], p_)); });
    for (size_t i = 0; i < dirs.size(); ++i) {
      if (!made[i]->ok()) return made[i]->error_info();
      cache_[dirs[i]] = std::move(*made[i]).value();
    }
    std::vector<Association> out(pairs.size());
    ParallelFor(pairs.size(), threads_, [&](size_t i) {
      out[i] = Associate(*pairs[i].first, cache_.at(dir_of[pairs[i].first]), *pairs[i].second,
                         cache_.at(dir_of[pairs[i].second]));
    });
    return out;
  }

 private:
  Association Associate(const ClusterCloud& a, const CaptureFeatures& fa, const ClusterCloud& b,
                        const CaptureFeatures& fb) const {
    // Fruitlets with a cloud take part (as in the other methods); every detection is reported.
    std::vector<int> ids_a, ids_b, all_a, all_b;
    for (const auto& f : a.fruitlets) {
      all_a.push_back(f.id);
      if (!f.points.empty()) ids_a.push_back(f.id);
    }
    for (const auto& f : b.fruitlets) {
      all_b.push_back(f.id);
      if (!f.points.empty()) ids_b.push_back(f.id);
    }
    Association r;
    // The dense matches between the masks, then the two views' epipolar geometry by RANSAC over
    // them and the detected features' matches: a dense match votes when it agrees with it.
    const auto dense = MutualMatches(fa.grid_descriptors, fb.grid_descriptors, 1.f);
    const auto sparse = MutualMatches(fa.descriptors, fb.descriptors, p_.ratio);
    std::vector<cv::Point2f> pa, pb;
    for (const auto& [i, j] : dense) pa.push_back(fa.grid[i].pt), pb.push_back(fb.grid[j].pt);
    for (const auto& [i, j] : sparse) pa.push_back(fa.keypoints[i].pt), pb.push_back(fb.keypoints[j].pt);
    std::vector<uchar> inlier(pa.size(), 1);
    if (pa.size() >= 8) {
      cv::Mat F = cv::findFundamentalMat(pa, pb, cv::FM_RANSAC, p_.ransac_px, 0.999, inlier);
      if (F.rows != 3) inlier.assign(pa.size(), 1);  // degenerate: no check
    }
    std::map<std::pair<int, int>, int> votes;
    for (size_t k = 0; k < dense.size(); ++k)
      if (inlier[k]) ++votes[{fa.grid_mask[dense[k].first], fb.grid_mask[dense[k].second]}];
    std::vector<std::vector<double>> cost(ids_a.size(), std::vector<double>(ids_b.size(), 0));
    for (size_t i = 0; i < ids_a.size(); ++i)
      for (size_t j = 0; j < ids_b.size(); ++j)
        if (auto it = votes.find({ids_a[i], ids_b[j]}); it != votes.end()) cost[i][j] = -it->second;
    if (!ids_a.empty() && !ids_b.empty()) {
      const std::vector<int> col = HungarianAssign(cost);
      for (size_t i = 0; i < ids_a.size(); ++i)
        if (col[i] >= 0 && -cost[i][col[i]] >= p_.min_votes)
          r.matches.push_back({ids_a[i], ids_b[col[i]], float(-cost[i][col[i]])});
    }
    CompleteUnmatched(r, all_a, all_b);
    return r;
  }

  FeatAssocParams p_;
  int threads_;
  std::map<std::string, CaptureFeatures> cache_;  // by capture folder
};

}  // namespace

std::unique_ptr<Associator> MakeFeatAssociator(const FeatAssocParams& p, int threads) {
  return std::make_unique<FeatAssociator>(p, threads);
}

}  // namespace pomona
