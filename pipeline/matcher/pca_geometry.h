// The host-side geometry of the matcher's inputs (tools/train/model.py, float64): the shape
// encoder's normalisation of a fruitlet in its PCA frame and the positional descriptor's box
// corners.
#pragma once
#include <array>
#include <vector>

#include "pomona/matcher_config.h"

namespace pomona {

// model.py shape_normalize: the cloud in its PCA frame, scaled to unit RMS radius.
std::vector<std::array<double, 3>> ShapeNormalize(const Cloud& c);
// model.py position_corners: 12 numbers (the 4 PCA-box corners at the median third
// coordinate) or, with box, 24 (the full box's 8 corners).
std::vector<double> PositionCorners(const Cloud& c, bool box = false);

}  // namespace pomona
