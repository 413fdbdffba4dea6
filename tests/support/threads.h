#pragma once
// The scheduling of this process's threads, by name (what pthread_setname_np gave them).

#include <sched.h>

#include <string>

#include "sprr/agents/core/clock.h"

namespace sprr::test {

/// The scheduling policy (SCHED_OTHER, SCHED_FIFO, ...) of this process's thread named
/// `name`, or -1 when there is none.
inline int ThreadPolicy(const std::string& name) {
  for (const agents::ThreadCpu& t : agents::ThreadCpuTimes()) {
    if (agents::ThreadName(t.tid) == name) return sched_getscheduler(t.tid);
  }
  return -1;
}

}  // namespace sprr::test
