// AssociatorOptions: which association method pairs fruitlets across captures (the tracker's,
// a batch run's, an evaluation's), chosen by name.
#pragma once
#include <string>

namespace pomona {

struct AssociatorOptions {
  std::string method = "transformer";  // transformer | icp | desc | feat
  std::string model;                   // transformer: safetensors file ("" = shipped model)
  std::string ablation;                // "", no-shape, no-pos, no-pretrain: picks the shipped ablation model
  bool scans = false;                  // laser scans of plants: the shipped plant model is the default
  std::string params;                  // baselines: JSON file with tuned parameters ("" = defaults)
  int threads = 0;                     // baselines: 0 = cores
};

}  // namespace pomona
