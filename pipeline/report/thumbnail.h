// A capture's thumbnail with each fruitlet's id on it, for the season report's cluster pages.
// From the capture folder: the left image cropped to the masks (with a margin), each mask
// outlined and labelled with its fruitlet's number, written as JPEG. Without the folder (a
// store read on another machine): an inline SVG of the fruitlets' stored points seen from the
// camera (x right, y down), labelled the same way.
#pragma once
#include <map>
#include <string>

#include "pomona/cluster.h"
#include "runtime/result.h"

namespace pomona {

// labels: mask id -> the text drawn on it (its fruitlet number); masks without one are outlined
// in grey. Writes `path` (temp sibling, renamed) from the capture folder `capture_dir`.
Status WriteCaptureThumbnail(const std::string& capture_dir, const std::map<int, std::string>& labels,
                             const std::string& path, int width = 360);

// The same from a capture's clouds (centred points plus the capture's offset: camera frame).
std::string CloudThumbnailSvg(const ClusterCloud& cloud, const std::map<int, std::string>& labels, int width = 360);

}  // namespace pomona
