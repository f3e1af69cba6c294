// StageTime: the wall time of one named stage (extraction, association, ...) over the runs so far.
#pragma once
#include <string>

namespace pomona {

struct StageTime {
  std::string stage;
  double ms = 0;
  std::string note;  // e.g. "830 fruitlets encoded, 4200 reused"
};

}  // namespace pomona
