// The paper's Fig. 5 picture: the two left images side by side, every fruitlet's mask
// outline and id, and a line per match; with labels, correct matches green, false ones red
// and missed true matches orange (dashed).
#pragma once
#include <opencv2/core.hpp>

#include "pipeline/assoc/association.h"
#include "pomona/capture.h"

namespace pomona {

cv::Mat3b DrawAssociation(const Capture& a, const Capture& b, const Association& r);

}  // namespace pomona
