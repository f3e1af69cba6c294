// The on-disk form of a capture's fruitlet clouds (what `pomona extract` writes and the
// association stage reads): PLY with x, y, z (metres, centred per image) and instance (mask
// id) per point, and header comments
//   pomona offset X Y Z          the centring offset (add it back for camera coordinates)
//   pomona tag_id N|none         the AprilTag seen in the left image
//   pomona detections A,B,...    every mask id, also those left without a cloud
#pragma once
#include "pomona/ply.h"
#include "pipeline/clouds/capture_clouds.h"

namespace pomona {

PlyCloud ToPly(const CaptureClouds& c);

}  // namespace pomona
