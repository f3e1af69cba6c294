// Disparity refinement on the device: bilateral filter (paper), left-right consistency check
// (when a right-view disparity is given) and depth-discontinuity filter, for a batch of
// same-size images in one stream (three dispatches for the whole batch, one submit).
#pragma once
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "kernels/stereo/bilateral.h"
#include "kernels/stereo/discontinuity.h"
#include "kernels/stereo/lr_check.h"
#include "runtime/stream.h"

namespace pomona {

struct RefineOptions {
  bool bilateral = true;
  bool lr_check = true;       // used only when right-view disparities are given
  bool discontinuity = true;
  float lr_max_diff = 1.0f;   // px
  float discontinuity_ratio = 0.01f;
  BilateralParams bilateral_params;
};

class DisparityRefiner {
 public:
  static Result<DisparityRefiner> Create(std::shared_ptr<Context> ctx, const RefineOptions& options = {});
  // lefts: same size, float px, <= 0 / non-finite invalid; rights: empty or one per left.
  // Output: refined disparities, 0 = invalid.
  Result<std::vector<cv::Mat1f>> Run(const std::vector<cv::Mat1f>& lefts, const std::vector<cv::Mat1f>& rights = {},
                                     std::vector<KernelTiming>* timings = nullptr) const;

 private:
  std::shared_ptr<Context> ctx_;
  RefineOptions opt_;
  std::shared_ptr<Bilateral> bilateral_;
  std::shared_ptr<LrCheck> lr_;
  std::shared_ptr<Discontinuity> disc_;
};

}  // namespace pomona
