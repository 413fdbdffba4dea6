#include "sprr/agents/core/clock.h"

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

namespace sprr::agents {
namespace {

volatile std::sig_atomic_t g_stop_signals = 0;
std::int64_t g_clock_offset_ns = 0;

volatile std::sig_atomic_t g_planner_hung = 0;

extern "C" void OnPlannerFaultSignal(int signal) {
  g_planner_hung = signal == kHangPlannerSignal ? 1 : 0;
}

extern "C" void OnStopSignal(int /*signal*/) {
  if (g_stop_signals < 2) g_stop_signals = g_stop_signals + 1;
}

}  // namespace

std::int64_t SecondsToNs(double t_s) {
  if (std::isnan(t_s)) return 0;
  const double ns = t_s * 1e9;
  constexpr auto kMax = static_cast<double>(std::numeric_limits<std::int64_t>::max());
  if (!(std::abs(ns) < kMax))
    return ns > 0 ? std::numeric_limits<std::int64_t>::max()
                  : std::numeric_limits<std::int64_t>::min();
  return static_cast<std::int64_t>(std::llround(ns));
}

std::int64_t SystemNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
             .count() +
         g_clock_offset_ns;
}

void SetClockOffsetNs(std::int64_t offset_ns) { g_clock_offset_ns = offset_ns; }

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

int CurrentThreadId() { return static_cast<int>(syscall(SYS_gettid)); }

std::vector<ThreadCpu> ThreadCpuTimes() {
  std::vector<ThreadCpu> threads;
  DIR* dir = opendir("/proc/self/task");
  if (dir == nullptr) return threads;
  while (const dirent* entry = readdir(dir)) {
    char* end = nullptr;
    const long tid = std::strtol(entry->d_name, &end, 10);
    if (end == entry->d_name || *end != '\0' || tid <= 0) continue;
    // The CPU clock of one thread of this process, as pthread_getcpuclockid makes it (the
    // kernel's MAKE_THREAD_CPUCLOCK: the id inverted, shifted by 3, the per-thread scheduler
    // clock in the low bits), for threads this process did not start and has no handle of.
    const auto clock =
        static_cast<clockid_t>((~static_cast<unsigned>(tid) << 3) | 6U);  // 6: per-thread sched
    timespec ts{};
    if (clock_gettime(clock, &ts) != 0) continue;  // ended meanwhile
    ThreadCpu t;
    t.tid = static_cast<int>(tid);
    t.cpu_s = static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
    threads.push_back(t);
  }
  closedir(dir);
  return threads;
}

std::string ThreadName(int tid) {
  std::ifstream comm("/proc/self/task/" + std::to_string(tid) + "/comm");
  std::string name;
  std::getline(comm, name);
  return name;
}

bool SetRealtimePriority(int priority, std::string* error) {
  return SetThreadRealtimePriority(pthread_self(), priority, error);
}

bool SetThreadRealtimePriority(pthread_t thread, int priority, std::string* error) {
  sched_param param{};
  param.sched_priority = priority;
  const int code = pthread_setschedparam(thread, priority > 0 ? SCHED_FIFO : SCHED_OTHER, &param);
  if (code == 0) return true;
  *error =
      std::string("SCHED_FIFO priority ") + std::to_string(priority) + ": " + std::strerror(code);
  return false;
}

bool CpuLatencyRequest::Hold(int us, std::string* error, const char* device) {
  Release();
  if (us < 0) {
    *error = "CPU latency " + std::to_string(us) + " us: must be >= 0";
    return false;
  }
  const int fd = open(device, O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    *error = std::string(device) + ": " + std::strerror(errno);
    return false;
  }
  // The request is the 32-bit value itself, in the machine's byte order.
  const std::int32_t value = us;
  if (write(fd, &value, sizeof(value)) != static_cast<ssize_t>(sizeof(value))) {
    *error =
        std::string(device) + ": writing " + std::to_string(us) + " us: " + std::strerror(errno);
    close(fd);
    return false;
  }
  fd_ = fd;
  return true;
}

void CpuLatencyRequest::Release() {
  if (fd_ < 0) return;
  close(fd_);
  fd_ = -1;
}

std::vector<int> AllowedCpus() {
  std::vector<int> cpus;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu)
    if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
  return cpus;
}

bool PinToCpu(int cpu, std::string* error) {
  const std::vector<int> allowed = AllowedCpus();
  if (std::find(allowed.begin(), allowed.end(), cpu) == allowed.end()) {
    std::string list;
    for (const int c : allowed) list += (list.empty() ? "" : " ") + std::to_string(c);
    *error = "CPU " + std::to_string(cpu) + " is not one this process may run on (" + list + ")";
    return false;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof(set), &set) == 0) return true;
  *error = "CPU " + std::to_string(cpu) + ": " + std::strerror(errno);
  return false;
}

namespace {

// Touches kPrefaultStackBytes of the calling thread's stack, one write a page: the frames its
// loop goes down to are mapped before the loop runs. Not inlined, so that the array lives in a
// frame of its own below the caller's.
[[gnu::noinline]] void TouchStack() {
  constexpr std::size_t kPage = 4096;
  volatile unsigned char frame[kPrefaultStackBytes];
  for (std::size_t i = 0; i < sizeof(frame); i += kPage) frame[i] = 0;
}

}  // namespace

std::size_t PrefaultForRealtime() {
  TouchStack();
  // Every read-only mapping of a file (code and constants of the executable and the
  // libraries): their pages are in the page cache already, only this process's page tables
  // lack them. Writable ones are left alone: populating them read-only would only move the
  // fault to the first write.
  std::ifstream maps("/proc/self/maps");
  std::size_t populated = 0;
  std::string line;
  while (std::getline(maps, line)) {
    std::istringstream fields(line);
    std::string range, perms, offset, device;
    std::uint64_t inode = 0;
    if (!(fields >> range >> perms >> offset >> device >> inode)) continue;
    const std::size_t dash = range.find('-');
    if (inode == 0 || perms.size() < 2 || perms[0] != 'r' || perms[1] == 'w' ||
        dash == std::string::npos)
      continue;
    const std::uintptr_t start = std::strtoull(range.c_str(), nullptr, 16);
    const std::uintptr_t end = std::strtoull(range.c_str() + dash + 1, nullptr, 16);
    if (end > start &&
        madvise(reinterpret_cast<void*>(start), end - start, MADV_POPULATE_READ) == 0)
      populated += end - start;
  }
  return populated;
}

PiMutex::PiMutex() {
  pthread_mutexattr_t attr;
  pthread_mutexattr_init(&attr);
  // Supported by every Linux libc; should it fail, the mutex is a plain one, which is still a
  // mutex (inheritance is a scheduling aid, not a correctness one).
  pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
  pthread_mutex_init(&mutex_, &attr);
  pthread_mutexattr_destroy(&attr);
}

PiMutex::~PiMutex() { pthread_mutex_destroy(&mutex_); }

void PiMutex::lock() {
  const int code = pthread_mutex_lock(&mutex_);
  if (code != 0) throw std::system_error(code, std::generic_category(), "PiMutex::lock");
}

void PiMutex::unlock() { pthread_mutex_unlock(&mutex_); }

void SystemClock::SleepUntilNs(std::int64_t wall_ns) {
  const std::int64_t host_ns = wall_ns - g_clock_offset_ns;  // the kernel's clock has no offset
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(host_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(host_ns % kNsPerS);
  // Early only for a stop signal that arrives during this sleep: one that came before must
  // not turn every later sleep into a busy loop (the launcher sleeps on through its shutdown).
  const int signals_before = StopSignals();
  while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (StopSignals() != signals_before) return;
  }
}

void ManualClock::SleepUntilNs(std::int64_t wall_ns) {
  if (wall_ns > now_ns_) now_ns_ = wall_ns;
  if (on_advance) on_advance(now_ns_);
}

void InstallStopHandlers() {
  struct sigaction sa = {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool StopRequested() { return g_stop_signals != 0; }

void InstallPlannerFaultHandlers() {
  struct sigaction sa = {};
  sa.sa_handler = OnPlannerFaultSignal;
  sa.sa_flags = SA_RESTART;
  sigemptyset(&sa.sa_mask);
  sigaction(kHangPlannerSignal, &sa, nullptr);
  sigaction(kReleasePlannerSignal, &sa, nullptr);
  // One sent while they were blocked (PlannerFaultSignals) is delivered now.
  const sigset_t faults = PlannerFaultSignals();
  sigprocmask(SIG_UNBLOCK, &faults, nullptr);
}

sigset_t PlannerFaultSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, kHangPlannerSignal);
  sigaddset(&set, kReleasePlannerSignal);
  return set;
}

bool PlannerHangRequested() { return g_planner_hung != 0; }

int StopSignals() { return g_stop_signals; }

}  // namespace sprr::agents
