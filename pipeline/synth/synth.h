// `pomona synth`: writes a labelled synthetic dataset (captures + pairs.json + the parameters
// used, synth_params.json). Output goes to a temp folder renamed into place at the end.
// Same parameters (seed included) and same rig files give the same bytes for any thread count.
#pragma once
#include <functional>
#include <string>

#include "pomona/capture.h"
#include "pipeline/synth/params.h"

namespace pomona {

struct SynthSummary {
  int clusters = 0, captures = 0, pairs = 0;
  std::string rig;  // where the intrinsics came from
};

// The rig for a capture date: the nearest date of the built-in hand-held rig (or of the files
// under camera_info_dir/handheld when named), or the custom rig of the params. Exposed for tests.
struct RigCatalog {
  std::vector<std::pair<std::string, CameraInfo>> by_date;  // YYYY-MM-DD, camera
  CameraInfo fallback;
  std::string source;
  const CameraInfo& For(const std::string& date) const;
};
Result<RigCatalog> LoadRigs(const SynthParams& p);

// progress(done, total) is called from worker threads, serialized.
Result<SynthSummary> GenerateDataset(const SynthParams& p, const std::string& out_dir, int threads,
                                     const std::function<void(int, int)>& progress = {});

// One capture, rendered in memory (exposed so tests can check single captures cheaply).
Result<Capture> SynthesizeCapture(const SynthParams& p, const RigCatalog& rigs, int cluster, int session, int day,
                                  int shot, const std::string& date);

}  // namespace pomona
