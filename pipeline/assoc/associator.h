// One interface for every association method, so batch runs and evaluation treat the
// transformer and the baselines alike. A method takes a whole batch of pairs at once: the
// transformer records them into one device submission, the baselines run them on threads.
// The factory over every method is pipeline/methods/methods.h (it includes the methods, which
// include this interface: no directory includes one that includes it back).
#pragma once
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/assoc/association.h"
#include "pomona/cluster.h"
#include "pomona/stage_time.h"
#include "runtime/result.h"

namespace pomona {

using CloudPair = std::pair<const ClusterCloud*, const ClusterCloud*>;  // (earlier A, later B)

class Associator {
 public:
  virtual ~Associator() = default;
  virtual std::string name() const = 0;
  virtual Result<std::vector<Association>> Run(const std::vector<CloudPair>& pairs) = 0;
  virtual std::vector<StageTime> StageTimes() const { return {}; }
  // Named counts over the runs so far (the transformer's device work: submits, host waits,
  // barriers, dispatches, staged bytes), for `batch --stats`; summed over workers.
  virtual std::vector<std::pair<std::string, double>> Counters() const { return {}; }
};

}  // namespace pomona
