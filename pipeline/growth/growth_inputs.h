// The inputs of `pomona growth`: capture folders named on the command line, and the clouds
// `pomona extract-dataset` already wrote for them.
#pragma once
#include <string>
#include <vector>

namespace pomona {

// Capture folders as given; a folder without capture.json that holds capture folders stands
// for them (sorted). A folder with none is kept as it is, for Capture::Load to report.
std::vector<std::string> ExpandCaptureFolders(const std::vector<std::string>& args);

// The capture's cloud extracted by `pomona extract-dataset`, ../clouds/<name>.ply beside the
// capture folder; "" when there is none.
std::string CachedCapturePly(const std::string& capture_dir);

}  // namespace pomona
