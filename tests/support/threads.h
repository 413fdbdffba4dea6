#pragma once
// The scheduling of this process's threads, by name (what pthread_setname_np gave them).

#include <sched.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace sprr::test {

/// The scheduling policy (SCHED_OTHER, SCHED_FIFO, ...) of this process's thread named
/// `name`, or -1 when there is none.
inline int ThreadPolicy(const std::string& name) {
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string got;
    std::getline(comm, got);
    if (got == name) return sched_getscheduler(std::stoi(task.path().filename()));
  }
  return -1;
}

}  // namespace sprr::test
