// Capture: one stereo capture of a fruitlet cluster (left / right images as cv::Mat, masks,
// camera, date, cluster), read from and written to a capture folder.
#pragma once
#include "pipeline/capture/capture.h"
