// Milliseconds of wall time since `t0` on the steady clock: the stage timings the pipeline
// reports.
#pragma once
#include <chrono>

namespace pomona {

inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace pomona
