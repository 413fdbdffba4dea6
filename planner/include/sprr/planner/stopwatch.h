#pragma once
// Wall-clock stage timing for the in-flight timing logs (steady clock, milliseconds).

#include <chrono>

namespace sprr::planner {

using StageClock = std::chrono::steady_clock;

/// Milliseconds elapsed since start.
inline double MsSince(StageClock::time_point start) {
  return std::chrono::duration<double, std::milli>(StageClock::now() - start).count();
}

}  // namespace sprr::planner
