// Detector imperfection on top of the exact visible-pixel instance masks: fruitlets missed
// (always when tiny or mostly hidden, sometimes at random), masks grown or shrunk by a few
// pixels, and now and then a false mask on a leaf, the bud or the branch.
#pragma once
#include <map>
#include <opencv2/core.hpp>
#include <vector>

#include "pomona/mask.h"
#include "pipeline/synth/params.h"
#include "pipeline/synth/rng.h"

namespace pomona::synth {

struct Detections {
  std::vector<Mask> masks;            // ids 1..M in random order
  std::map<int, int> mask_fruitlet;   // mask id -> fruitlet index (-1: false detection)
  std::vector<bool> detected;         // per fruitlet
  std::vector<int> visible;           // per fruitlet: visible pixels (before the detector)
};

Detections SimulateDetector(const cv::Mat1b& object, const std::vector<int>& unoccluded, const SynthParams& p, Rng& rng);

}  // namespace pomona::synth
