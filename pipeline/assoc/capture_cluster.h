// A capture's fruitlets for association, whatever its kind: scan captures carry clouds.ply;
// image captures are extracted on the device (disparity, refinement, clouds, AprilTag).
#pragma once
#include <memory>
#include <vector>

#include "pomona/cluster.h"
#include "pomona/capture.h"
#include "runtime/context.h"

namespace pomona {

// ClusterCloud from an already-loaded PLY (clouds.ply or the extract output).
ClusterCloud ClusterFromPly(const PlyCloud& ply, const std::string& source);

// All captures in one extraction batch; ctx may be null when every capture is a scan.
Result<std::vector<ClusterCloud>> CaptureClusters(const std::shared_ptr<Context>& ctx,
                                                  const std::vector<const Capture*>& captures);

}  // namespace pomona
