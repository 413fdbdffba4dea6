#pragma once
// The one clock of agents/: nanosecond stamps on the system clock (UTC since the Unix epoch,
// what every message carries), mission time from an epoch, and the Clock interface the life
// cycles (MissionRunner, RefereeNode, Launcher) sleep on, so that their tests run on a
// ManualClock without waiting.

#include <pthread.h>

#include <csignal>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sprr::agents {

inline constexpr std::int64_t kNsPerS = 1'000'000'000;

/// Seconds as nanoseconds, rounded to the nearest; saturates at the int64 range, NaN is 0.
std::int64_t SecondsToNs(double t_s);
/// Nanoseconds as seconds.
inline double NsToSeconds(std::int64_t ns) { return static_cast<double>(ns) / 1e9; }
/// The stamp of mission time t_s: epoch_ns + round(t_s * 1e9).
inline std::int64_t StampNs(std::int64_t epoch_ns, double t_s) {
  return epoch_ns + SecondsToNs(t_s);
}

/// The system clock now, nanoseconds since the Unix epoch (plus the process's clock offset).
std::int64_t SystemNowNs();
/// A test knob for fault campaigns (sprr_agent --clock-offset-ms): from now on this process's
/// SystemNowNs runs offset_ns ahead (negative: behind) of the host's clock, as if its host's
/// clock were off. Set once at start, before any thread reads the clock.
void SetClockOffsetNs(std::int64_t offset_ns);
/// CPU time of the whole process (every thread), seconds.
double ProcessCpuSeconds();
/// The names this stack gives its own threads (pthread_setname_np), so that top -H, perf and
/// ThreadCpuTimes tell them from the middleware's: a drone's planner, its exchange's send
/// thread, and the log writer. A drone's control loop runs on its process's main thread.
inline constexpr const char* kPlannerThreadName = "sprr_planner";
inline constexpr const char* kSendThreadName = "sprr_send";
inline constexpr const char* kLogThreadName = "sprr_logs";
/// The calling thread's id (gettid): what ThreadCpuTimes lists it under.
int CurrentThreadId();
/// One thread of this process and the CPU time it has run since it started.
struct ThreadCpu {
  int tid = 0;
  double cpu_s = 0.0;
  std::string name;  ///< ThreadName(tid), where the caller asks for it
};
/// Every thread of this process now (/proc/self/task) and its CPU time, read from its own CPU
/// clock: a system call a thread and no file, so that a real-time loop can take it at its
/// start and end. Names are left empty. Empty when /proc cannot tell; a thread that ends while
/// it is read is left out.
std::vector<ThreadCpu> ThreadCpuTimes();
/// The name of thread tid of this process (/proc/self/task/<tid>/comm); empty if it has ended.
std::string ThreadName(int tid);
/// Puts the calling thread under SCHED_FIFO at `priority` (1..99), so that it preempts every
/// normally scheduled thread of the host when it wakes: a flight controller's loop; 0 puts it
/// back under the normal scheduler. Threads it starts afterwards inherit it. False with *error
/// saying why (no CAP_SYS_NICE, say): the thread keeps its scheduling.
bool SetRealtimePriority(int priority, std::string* error);
/// The same for another thread of this process (a std::thread's native_handle()).
bool SetThreadRealtimePriority(pthread_t thread, int priority, std::string* error);
/// The kernel's CPU latency QoS device: while a process holds a request open on it, no core
/// enters an idle state that takes longer than the request's microseconds to leave.
inline constexpr const char* kCpuLatencyDevice = "/dev/cpu_dma_latency";
/// A CPU latency bound meaning none: the kernel's own idle states (sprr_agent and sprr_launch
/// --cpu-latency-us absent or off; a report's cpu_latency_us when none was held).
inline constexpr int kNoCpuLatency = -1;

/// A request for a bound on how long a core may take to wake from idle (the kernel's CPU
/// latency QoS, what cyclictest holds while it measures), held while this object lives. At 0
/// no core halts: an idle core polls until the next thread is due. On a virtual machine a
/// halted virtual core hands its physical one back to the host; the thread that runs first
/// after the wake-up pays for what the host did meanwhile, and every thread runs slower than on
/// a core kept awake (README "Deadlines", the cores' idle states). The price is a core that
/// never sleeps: the host sees it busy, and may stop it more often. The kernel drops the
/// request when the file closes, so a killed process never leaves it behind.
class CpuLatencyRequest {
 public:
  CpuLatencyRequest() = default;
  ~CpuLatencyRequest() { Release(); }
  CpuLatencyRequest(const CpuLatencyRequest&) = delete;
  CpuLatencyRequest& operator=(const CpuLatencyRequest&) = delete;

  /// Asks for at most `us` microseconds (>= 0) through `device` (replacing an earlier request
  /// of this object). False with *error naming the device and why (not root, say): nothing is
  /// held then.
  bool Hold(int us, std::string* error, const char* device = kCpuLatencyDevice);
  /// Withdraws the request (nothing if none is held).
  void Release();
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

/// The CPUs this process may run on (its affinity), ascending.
std::vector<int> AllowedCpus();
/// Runs the calling thread on CPU `cpu` only; threads it starts afterwards inherit it, so a
/// process that calls it first has all its threads there. False with *error saying why (not
/// one of AllowedCpus(), say): the thread keeps its affinity.
bool PinToCpu(int cpu, std::string* error);

/// How much of the calling thread's stack PrefaultForRealtime maps in.
inline constexpr std::size_t kPrefaultStackBytes = 256 * 1024;
/// Before a thread goes real time: maps in the pages it would otherwise fault on the first time
/// it runs them, kPrefaultStackBytes of its stack and every read-only mapping of a file (the
/// code and constants of the executable and its libraries: pages the page cache holds already,
/// shared with every other process), so that a control tick does not wait for the kernel to
/// map the maths library's tables the first time it flies (tens of microseconds a page on a
/// virtual machine). Returns the bytes of file mappings populated; without MADV_POPULATE_READ
/// (Linux < 5.14) none, and the pages are faulted in as before.
std::size_t PrefaultForRealtime();

/// Reserves room for n elements in *v and writes all of it once: a reserve alone leaves the
/// pages unmapped, and a real-time loop that fills the vector would take a page fault every
/// page's worth of elements.
template <typename T, typename Allocator>
void ReserveWritten(std::vector<T, Allocator>* v, std::size_t n) {
  v->resize(n);
  v->clear();
}

/// A mutex with priority inheritance (PTHREAD_PRIO_INHERIT), for data a real-time thread shares
/// with normally scheduled ones: while the control loop waits on it, its holder (a middleware
/// thread, say, that any real-time thread of the host may otherwise preempt for milliseconds)
/// runs at the loop's priority until it lets go. BasicLockable: std::lock_guard takes it.
class PiMutex {
 public:
  PiMutex();
  ~PiMutex();
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;
  void lock();
  void unlock();

 private:
  pthread_mutex_t mutex_;
};

/// What a life cycle reads the time from and sleeps on.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t NowNs() = 0;
  /// Returns when NowNs() >= wall_ns, or early when a stop signal arrives meanwhile.
  virtual void SleepUntilNs(std::int64_t wall_ns) = 0;
  void SleepForS(double s) { SleepUntilNs(NowNs() + SecondsToNs(s)); }
};

/// The system clock; sleeps with clock_nanosleep on CLOCK_REALTIME.
class SystemClock final : public Clock {
 public:
  std::int64_t NowNs() override { return SystemNowNs(); }
  void SleepUntilNs(std::int64_t wall_ns) override;
};

/// A clock that only moves when slept on or advanced: SleepUntilNs jumps to the instant asked
/// (never backwards) and then calls on_advance, where a test plays the world's part (delivers
/// samples, changes what a fake process reports). For tests of the life cycles.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_ns) : now_ns_(start_ns) {}
  std::int64_t NowNs() override { return now_ns_; }
  void SleepUntilNs(std::int64_t wall_ns) override;
  void AdvanceS(double s) { SleepUntilNs(now_ns_ + SecondsToNs(s)); }
  std::function<void(std::int64_t now_ns)> on_advance;

 private:
  std::int64_t now_ns_;
};

/// Installs SIGINT/SIGTERM handlers that only count the signals (async-signal-safe).
void InstallStopHandlers();
/// Whether SIGINT or SIGTERM has arrived.
bool StopRequested();
/// How many have arrived (capped at 2: the launcher kills everything on the second).
int StopSignals();

/// Fault injection (launch.faults hang_planner / release_planner): the signal that hangs a
/// drone's planner and the one that releases it.
inline constexpr int kHangPlannerSignal = SIGUSR1;
inline constexpr int kReleasePlannerSignal = SIGUSR2;
/// Those two as a set: sprr_launch starts its children with it blocked, so that one sent before
/// the handlers exist stays pending instead of killing the drone. Async-signal-safe.
sigset_t PlannerFaultSignals();
/// Installs their handlers (they only set a flag, async-signal-safe) and unblocks them; call
/// it before any thread starts.
void InstallPlannerFaultHandlers();
/// Whether the last of those signals was kHangPlannerSignal.
bool PlannerHangRequested();

}  // namespace sprr::agents
