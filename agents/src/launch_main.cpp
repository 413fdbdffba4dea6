// sprr_launch: runs one scenario of the distributed stack (DESIGN.md section 7) on this host.
// It starts the referee and one process per drone, applies the scenario's fault schedule,
// forwards Ctrl-C, reaps every process (escalating to SIGTERM and SIGKILL when one hangs) and
// then writes the run summary (run_summary.h) and prints its headline numbers.

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "sprr/agents/cli.h"
#include "sprr/agents/run_summary.h"
#include "sprr/agents/scenario.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/world.h"

namespace {

namespace fs = std::filesystem;
using sprr::agents::FaultEvent;
using sprr::agents::FaultRecord;
using sprr::agents::kExitBadInput;
using sprr::agents::kMaxDomainId;
using sprr::agents::ParseCommandLine;
using sprr::agents::ProcessOutcome;
using sprr::agents::RunSummaryView;
using sprr::agents::Scenario;

constexpr int kExitCaptured = 0;
constexpr int kExitNotCaptured = 1;
constexpr int kExitCrashed = 3;

constexpr int kMinFreshDomain = 1;  ///< a fresh domain is in [1, 200]
constexpr int kFreshDomainCount = 200;
constexpr double kPollPeriodS = 0.01;    ///< reaping and scheduling period
constexpr double kTermToKillS = 3.0;     ///< SIGTERM, then SIGKILL this much later
constexpr double kSafetyMarginS = 60.0;  ///< the overall timeout beyond peer_wait_s + t_limit_s
constexpr double kShmCleanTimeoutS = 30.0;
constexpr int kExecFailedCode = 127;

constexpr const char* kAgentBinary = "sprr_agent";
constexpr const char* kRefereeBinary = "sprr_referee";

/// SIGINT/SIGTERM received by the launcher; the handler only counts (async-signal-safe).
volatile std::sig_atomic_t g_interrupts = 0;

extern "C" void OnInterrupt(int /*signal*/) {
  if (g_interrupts < 2) g_interrupts = g_interrupts + 1;
}

std::int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double SteadyS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string SignalName(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  return abbrev != nullptr ? std::string("SIG") + abbrev : "signal " + std::to_string(sig);
}

/// launch_events.csv: wall_ns,kind,drone,detail; drone is empty for the referee and for
/// launcher-wide events. Every line is flushed at once, so a killed launcher leaves a usable log.
class EventLog {
 public:
  explicit EventLog(const fs::path& path) : file_(std::fopen(path.c_str(), "we")) {
    if (file_ == nullptr)
      throw std::runtime_error(path.string() + ": cannot create: " + std::strerror(errno));
    std::fputs("wall_ns,kind,drone,detail\n", file_);
    std::fflush(file_);
  }
  ~EventLog() { std::fclose(file_); }
  EventLog(const EventLog&) = delete;
  EventLog& operator=(const EventLog&) = delete;

  void Write(const std::string& kind, int drone, std::string detail) {
    std::replace(detail.begin(), detail.end(), ',', ';');
    std::replace(detail.begin(), detail.end(), '\n', ' ');
    const std::string drone_field = drone >= 0 ? std::to_string(drone) : "";
    std::fprintf(file_, "%lld,%s,%s,%s\n", static_cast<long long>(WallNs()), kind.c_str(),
                 drone_field.c_str(), detail.c_str());
    std::fflush(file_);
  }

 private:
  std::FILE* file_;
};

struct Child {
  std::string name;  ///< "referee" or "drone_<K>"
  int drone = -1;    ///< -1 for the referee
  std::vector<std::string> argv;
  std::string output_path;  ///< stdout+stderr go here; empty = the launcher's own
  double start_delay_s = 0.0;

  pid_t pid = -1;
  bool started = false;
  bool cancelled = false;  ///< a delayed start that the end of the mission made moot
  bool reaped = false;
  int status = 0;
  bool stopped_by_fault = false;
  bool killed_by_fault = false;

  bool Live() const { return started && !reaped; }
};

/// fork + execv with the child in its own process group (a terminal's Ctrl-C reaches only the
/// launcher, which forwards it once), stdin from /dev/null, and SIGTERM if the launcher dies.
/// Returns the pid, or -1 with errno set if fork failed; an exec failure exits the child with 127.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& output_path) {
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();

  const pid_t pid = fork();
  if (pid != 0) {
    if (pid > 0) setpgid(pid, pid);  // also in the child: whichever runs first wins the race
    return pid;
  }
  setpgid(0, 0);
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) _exit(kExecFailedCode);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  const int null_fd = open("/dev/null", O_RDONLY);
  if (null_fd >= 0) {
    dup2(null_fd, STDIN_FILENO);
    close(null_fd);
  }
  if (!output_path.empty()) {
    const int fd = open(output_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
  }
  execv(args[0], args.data());
  const std::string message =
      std::string("sprr_launch: cannot run ") + args[0] + ": " + std::strerror(errno) + "\n";
  const ssize_t ignored = write(STDERR_FILENO, message.data(), message.size());
  static_cast<void>(ignored);
  _exit(kExecFailedCode);
}

std::optional<fs::path> FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return std::nullopt;
  std::istringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path candidate = fs::path(dir) / program;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return std::nullopt;
}

/// The executable's folder, from /proc/self/exe.
fs::path OwnFolder() {
  std::error_code error;
  const fs::path self = fs::read_symlink("/proc/self/exe", error);
  return error ? fs::current_path() : self.parent_path();
}

/// A fresh DDS domain in [1, 200] from the pid and the time, so that two runs started on one
/// host at different times or by different launchers rarely share a domain.
int FreshDomain() {
  const auto seconds = static_cast<std::uint64_t>(std::time(nullptr));
  const auto pid = static_cast<std::uint64_t>(getpid());
  return kMinFreshDomain + static_cast<int>((pid * 7919u + seconds) % kFreshDomainCount);
}

std::string Timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y%m%d-%H%M%S", &local);
  return buffer;
}

/// runs/<name>-<YYYYmmdd-HHMMSS> under the current directory; -2, -3, ... if that exists.
fs::path DefaultRunDir(const std::string& name) {
  const fs::path base = fs::current_path() / "runs" / (name + "-" + Timestamp());
  fs::path dir = base;
  for (int i = 2; fs::exists(dir); ++i) dir = base.string() + "-" + std::to_string(i);
  return dir;
}

const char* FaultActionName(FaultEvent::Action action) {
  switch (action) {
    case FaultEvent::Action::kKill:
      return "kill";
    case FaultEvent::Action::kStop:
      return "stop";
    case FaultEvent::Action::kResume:
      return "resume";
  }
  return "?";
}

int FaultSignal(FaultEvent::Action action) {
  switch (action) {
    case FaultEvent::Action::kKill:
      return SIGKILL;
    case FaultEvent::Action::kStop:
      return SIGSTOP;
    case FaultEvent::Action::kResume:
      return SIGCONT;
  }
  return 0;
}

std::string Join(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) out += (out.empty() ? "" : " ") + w;
  return out;
}

std::string Fixed(double value, int digits, const std::string& unit = "") {
  if (!std::isfinite(value)) return "n/a";
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(digits);
  out << value << unit;
  return out.str();
}

/// The launcher proper: owns the children, the event log and the schedule.
class Launcher {
 public:
  Launcher(const Scenario& scenario, fs::path run_dir, bool quiet)
      : scenario_(scenario),
        run_dir_(std::move(run_dir)),
        quiet_(quiet),
        log_(run_dir_ / "launch_events.csv") {}

  void Add(Child child) { children_.push_back(std::move(child)); }

  /// Runs every child to its end; returns when all started ones are reaped.
  void Run() {
    Child& referee = children_.front();
    StartChild(referee);
    for (Child& c : children_)
      if (c.drone >= 0 && c.start_delay_s <= 0.0) StartChild(c);
    t0_ = SteadyS();
    pending_faults_ = scenario_.launch.faults;
    std::stable_sort(pending_faults_.begin(), pending_faults_.end(),
                     [](const FaultEvent& a, const FaultEvent& b) { return a.at_s < b.at_s; });
    const double safety_timeout_s =
        scenario_.launch.peer_wait_s + scenario_.t_limit_s + kSafetyMarginS;

    int interrupts_seen = 0;
    while (true) {
      Reap();
      const double t = SteadyS() - t0_;

      const int interrupts = g_interrupts;
      if (interrupts > interrupts_seen) {
        interrupts_seen = interrupts;
        if (interrupts == 1) {
          log_.Write("interrupt", -1, "SIGINT forwarded to every live process");
          Say("interrupted: SIGINT forwarded; again to kill every process");
          SignalAll(SIGINT, "");
          BeginShutdown(t);
        } else {
          log_.Write("interrupt", -1, "second interrupt: SIGKILL to every live process");
          Say("second interrupt: killing every process");
          SignalAll(SIGKILL, "forced_kill");
          BeginShutdown(t);
          stage_ = Stage::kKilled;
        }
      }

      if (stage_ == Stage::kRunning) {
        if (referee.reaped) {
          Say("the referee has ended; the drones get " +
              Fixed(scenario_.launch.shutdown_grace_s, 1, " s") + " to exit");
          BeginShutdown(t);
        } else if (t >= safety_timeout_s) {
          log_.Write("interrupt", -1,
                     "safety timeout after " + Fixed(t, 1, " s") + ": SIGINT to every process");
          Say("safety timeout: SIGINT to every process");
          SignalAll(SIGINT, "");
          BeginShutdown(t);
        }
      }
      if (stage_ == Stage::kRunning) {
        for (Child& c : children_)
          if (c.drone >= 0 && !c.started && !c.cancelled && t >= c.start_delay_s) StartChild(c);
        ApplyDueFaults(t);
      }
      Escalate(t);

      const bool all_done = std::all_of(children_.begin(), children_.end(), [](const Child& c) {
        return c.reaped || (!c.started && c.cancelled);
      });
      if (all_done) break;
      SleepS(kPollPeriodS);
    }
  }

  /// `fastdds shm clean` (if on PATH) when any process died by a signal: a killed Fast DDS
  /// participant leaves its shared-memory segments and locks in /dev/shm.
  void CleanSharedMemoryIfNeeded() {
    const bool any_signalled = std::any_of(children_.begin(), children_.end(), [](const Child& c) {
      return c.reaped && WIFSIGNALED(c.status);
    });
    if (!any_signalled) return;
    const std::optional<fs::path> fastdds = FindOnPath("fastdds");
    if (!fastdds) return;
    const pid_t pid =
        Spawn({fastdds->string(), "shm", "clean"}, (run_dir_ / "shm_clean.log").string());
    if (pid < 0) return;
    const double deadline = SteadyS() + kShmCleanTimeoutS;
    int status = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
      if (SteadyS() > deadline) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        break;
      }
      SleepS(kPollPeriodS);
    }
  }

  std::vector<ProcessOutcome> Outcomes() const {
    std::vector<ProcessOutcome> out;
    for (const Child& c : children_) {
      if (!c.reaped) continue;
      ProcessOutcome o;
      o.name = c.name;
      o.drone = c.drone;
      o.pid = static_cast<int>(c.pid);
      o.exited = WIFEXITED(c.status);
      o.exit_code = o.exited ? WEXITSTATUS(c.status) : 0;
      o.signal = WIFSIGNALED(c.status) ? WTERMSIG(c.status) : 0;
      o.expected = !o.exited && o.signal == SIGKILL && c.killed_by_fault;
      out.push_back(o);
    }
    return out;
  }

  const std::vector<FaultRecord>& Faults() const { return applied_faults_; }

 private:
  enum class Stage { kRunning, kGrace, kTerminated, kKilled };

  static void SleepS(double s) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(s);
    ts.tv_nsec = static_cast<long>((s - static_cast<double>(ts.tv_sec)) * 1e9);
    nanosleep(&ts, nullptr);  // a signal may end it early: the loop polls again
  }

  void Say(const std::string& line) const {
    if (!quiet_) std::cerr << "sprr_launch: " << line << std::endl;
  }

  void StartChild(Child& c) {
    const pid_t pid = Spawn(c.argv, c.output_path);
    if (pid < 0) {
      // Could not even fork: recorded as an exit with the exec-failure code, so it counts as
      // a crash in the summary.
      log_.Write("exit", c.drone, c.name + ": fork failed: " + std::strerror(errno));
      c.started = c.reaped = true;
      c.status = kExecFailedCode << 8;  // as waitpid reports exit(127)
      return;
    }
    c.pid = pid;
    c.started = true;
    log_.Write("start", c.drone, c.name + " pid " + std::to_string(pid) + ": " + Join(c.argv));
    Say("started " + c.name + " (pid " + std::to_string(pid) + ")" +
        (c.output_path.empty() ? "" : ", log " + c.output_path));
  }

  Child* Find(pid_t pid) {
    for (Child& c : children_)
      if (c.Live() && c.pid == pid) return &c;
    return nullptr;
  }

  void Reap() {
    int status = 0;
    pid_t pid = 0;
    while ((pid = waitpid(-1, &status, WNOHANG)) > 0) {
      Child* c = Find(pid);
      if (c == nullptr) continue;
      c->reaped = true;
      c->status = status;
      if (WIFEXITED(status)) {
        log_.Write("exit", c->drone, c->name + " code " + std::to_string(WEXITSTATUS(status)));
        Say(c->name + " exited with code " + std::to_string(WEXITSTATUS(status)));
      } else if (WIFSIGNALED(status)) {
        const int sig = WTERMSIG(status);
        const bool fault = sig == SIGKILL && c->killed_by_fault;
        const std::string detail =
            c->name + " " + SignalName(sig) + (fault ? " (scheduled fault)" : "");
        log_.Write("signalled", c->drone, detail);
        Say(detail);
      }
    }
  }

  /// Sends sig to every live child; a child the schedule froze also gets SIGCONT so that it
  /// can act on it. kind: the event to log per child, or empty for none.
  void SignalAll(int sig, const std::string& kind) {
    for (Child& c : children_) {
      if (!c.Live()) continue;
      kill(c.pid, sig);
      if (c.stopped_by_fault && sig != SIGKILL) kill(c.pid, SIGCONT);
      if (!kind.empty()) log_.Write(kind, c.drone, c.name + " " + SignalName(sig));
    }
  }

  /// The mission is over (or being stopped): no more delayed starts or faults; escalation runs.
  void BeginShutdown(double t) {
    if (stage_ != Stage::kRunning) return;
    stage_ = Stage::kGrace;
    escalate_at_s_ = t + scenario_.launch.shutdown_grace_s;
    for (Child& c : children_) {
      if (c.started || c.cancelled) continue;
      c.cancelled = true;
      log_.Write("not_started", c.drone, c.name + ": the mission ended before its start delay");
    }
    for (const FaultEvent& f : pending_faults_)
      log_.Write(std::string("fault_") + FaultActionName(f.action), f.drone,
                 "skipped: the mission ended before at_s " + Fixed(f.at_s, 3));
    pending_faults_.clear();
  }

  void Escalate(double t) {
    if (t < escalate_at_s_) return;
    if (stage_ == Stage::kGrace) {
      if (AnyLive()) Say("processes still running: SIGTERM");
      SignalAll(SIGTERM, "forced_term");
      stage_ = Stage::kTerminated;
      escalate_at_s_ = t + kTermToKillS;
    } else if (stage_ == Stage::kTerminated) {
      if (AnyLive()) Say("processes still running: SIGKILL");
      SignalAll(SIGKILL, "forced_kill");
      stage_ = Stage::kKilled;
      escalate_at_s_ = std::numeric_limits<double>::infinity();
    }
  }

  bool AnyLive() const {
    return std::any_of(children_.begin(), children_.end(), [](const Child& c) { return c.Live(); });
  }

  void ApplyDueFaults(double t) {
    while (!pending_faults_.empty() && pending_faults_.front().at_s <= t) {
      const FaultEvent f = pending_faults_.front();
      pending_faults_.erase(pending_faults_.begin());
      const std::string kind = std::string("fault_") + FaultActionName(f.action);
      Child* target = nullptr;
      for (Child& c : children_)
        if (c.drone == f.drone) target = &c;
      if (target == nullptr || !target->Live()) {
        log_.Write(kind, f.drone, "skipped: the drone is not running");
        continue;
      }
      const int sig = FaultSignal(f.action);
      const std::int64_t wall_ns = WallNs();
      if (kill(target->pid, sig) != 0) {
        log_.Write(kind, f.drone, std::string("failed: ") + std::strerror(errno));
        continue;
      }
      if (f.action == FaultEvent::Action::kKill) target->killed_by_fault = true;
      if (f.action == FaultEvent::Action::kStop) target->stopped_by_fault = true;
      if (f.action == FaultEvent::Action::kResume) target->stopped_by_fault = false;
      log_.Write(kind, f.drone, target->name + " " + SignalName(sig) + " at " + Fixed(t, 3) + " s");
      Say("fault: " + SignalName(sig) + " to " + target->name);
      applied_faults_.push_back({wall_ns, f.drone, FaultActionName(f.action)});
    }
  }

  const Scenario& scenario_;
  fs::path run_dir_;
  bool quiet_;
  EventLog log_;
  std::vector<Child> children_;  ///< the referee first, then drones by id
  std::vector<FaultEvent> pending_faults_;
  std::vector<FaultRecord> applied_faults_;
  Stage stage_ = Stage::kRunning;
  double t0_ = 0.0;
  double escalate_at_s_ = std::numeric_limits<double>::infinity();
};

void PrintTable(const RunSummaryView& v, const Scenario& scenario, const fs::path& run_dir,
                int domain) {
  const double r_s = scenario.r_safe_m;
  const auto verdict = [](double value, bool ok) {
    return !std::isfinite(value) ? std::string("") : ok ? std::string("  OK") : "  BREACH";
  };
  std::ostringstream out;
  out << "\n=== " << scenario.name << " (domain " << domain << ") ===\n";
  out << "  phase                   " << (v.phase.empty() ? "n/a" : v.phase)
      << (v.reason.empty() ? "" : " (" + v.reason + ")") << "\n";
  out << "  captured                " << (v.captured ? "yes" : "no");
  if (v.captured) {
    out << " at " << Fixed(v.capture_time_s, 2, " s");
    if (v.captured_by >= 0) out << " by drone " << v.captured_by;
  }
  out << "\n";
  out << "  min pursuer separation  " << Fixed(v.min_pursuer_separation_m, 3, " m")
      << "  (2 r_s = " << Fixed(2.0 * r_s, 3, " m") << ")"
      << verdict(v.min_pursuer_separation_m, v.separation_ok) << "\n";
  out << "  min obstacle clearance  " << Fixed(v.min_obstacle_clearance_m, 3, " m")
      << "  (r_s = " << Fixed(r_s, 3, " m") << ")"
      << verdict(v.min_obstacle_clearance_m, v.clearance_ok) << "\n";
  out << "  rejected messages       " << v.rejected_messages << "\n";
  out << "  replan_cycle            p50 " << Fixed(v.replan_p50_ms, 2, " ms") << ", p99 "
      << Fixed(v.replan_p99_ms, 2, " ms") << "\n";
  out << "  CPU per drone           mean " << Fixed(v.mean_cpu_percent, 1, " %") << " (";
  for (std::size_t k = 0; k < v.cpu_percent_by_drone.size(); ++k)
    out << (k == 0 ? "" : ", ") << k << ": " << Fixed(v.cpu_percent_by_drone[k], 1);
  out << ")\n";
  out << "  crashed processes       " << v.crashed_processes;
  if (!v.crashed_names.empty()) out << " (" << Join(v.crashed_names) << ")";
  out << "\n";
  if (!v.missing_files.empty())
    out << "  missing files           " << Join(v.missing_files) << "\n";
  out << "  run folder              " << run_dir.string() << "\n";
  std::cout << out.str() << std::flush;
}

constexpr const char* kDescription =
    "sprr_launch: run one scenario of the distributed pursuit stack on this host.\n"
    "Starts `sprr_referee` (its output on this terminal), then one `sprr_agent` per drone\n"
    "(ids 0..n-1 pursuers, id n the evader; output in DIR/drone_<K>.log), each drone after its\n"
    "launch.start_delay_s. Applies launch.faults (kill = SIGKILL, stop = SIGSTOP, resume =\n"
    "SIGCONT) at at_s seconds after the drones were started. When the referee ends, the drones\n"
    "get launch.shutdown_grace_s to exit, then SIGTERM, then SIGKILL 3 s later; the same\n"
    "escalation follows Ctrl-C and the safety timeout (peers.wait_s + limits.t_limit_s + 60 s).\n"
    "Ctrl-C once: SIGINT to every process; twice: SIGKILL to every process.\n"
    "Writes DIR/scenario.yaml, DIR/launch_events.csv and DIR/summary.json, and prints a table.";

constexpr const char* kFooter =
    "Exit codes:\n"
    "  0  captured, and no process crashed\n"
    "  1  the mission ended without capture (no process crashed)\n"
    "  2  bad input: command line, scenario file, missing binaries, unusable run folder\n"
    "  3  a process crashed (exited non-zero, or died by a signal other than a scheduled\n"
    "     kill fault, including the launcher's own SIGTERM/SIGKILL at shutdown), whatever the\n"
    "     mission's outcome\n"
    "Domain: --domain, else network.domain_id of the scenario, else a fresh one in [1, 200]\n"
    "derived from the launcher's pid and the time: 1 + (pid * 7919 + unix_seconds) mod 200.";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kDescription, "sprr_launch"};
  std::string scenario_path;
  std::string out_arg;
  std::string bin_arg;
  int domain_arg = -1;
  bool quiet = false;
  app.add_option("scenario", scenario_path, "the scenario YAML file (deploy/scenarios/*.yaml)")
      ->required();
  app.add_option("--out", out_arg,
                 "run folder (created if absent); default runs/<name>-<YYYYmmdd-HHMMSS> under "
                 "the current directory");
  app.add_option("--domain", domain_arg,
                 "DDS domain id for every process; default network.domain_id, else a fresh one")
      ->check(CLI::Range(0, kMaxDomainId));
  app.add_option("--bin-dir", bin_arg,
                 "folder holding sprr_agent and sprr_referee; default the folder of sprr_launch");
  app.add_flag("--quiet", quiet,
               "no progress lines; the referee's output goes to DIR/referee.log; the result "
               "table is still printed");
  app.footer(kFooter);
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;

  Scenario scenario;
  try {
    scenario = sprr::agents::LoadScenario(scenario_path);
  } catch (const sprr::agents::ScenarioError& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << scenario_path << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  // Everything the processes will load, loaded and checked once before any starts: a bad map,
  // start or airframe is then one line and exit 2, not processes crashing one by one with the
  // reason only in a drone's log.
  try {
    const sprr::perception::World world = sprr::agents::LoadScenarioMap(scenario);
    const sprr::perception::KdTree tree(world.points);
    sprr::agents::ScenarioStart(scenario, world, tree);
    sprr::agents::ToTrialConfig(scenario);
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitBadInput;
  }

  const fs::path bin_dir = bin_arg.empty() ? OwnFolder() : fs::absolute(bin_arg);
  const fs::path agent_bin = bin_dir / kAgentBinary;
  const fs::path referee_bin = bin_dir / kRefereeBinary;
  for (const fs::path& bin : {agent_bin, referee_bin}) {
    if (access(bin.c_str(), X_OK) != 0) {
      std::cerr << "sprr_launch: " << bin.string() << ": "
                << (fs::exists(bin) ? "not executable" : "not found")
                << " (build the sprr_agent and sprr_referee targets, or pass --bin-dir)\n";
      return kExitBadInput;
    }
  }

  const int domain = domain_arg >= 0                   ? domain_arg
                     : scenario.network.domain_id >= 0 ? scenario.network.domain_id
                                                       : FreshDomain();
  const fs::path scenario_file = fs::absolute(scenario_path).lexically_normal();
  fs::path run_dir;
  try {
    run_dir = out_arg.empty() ? DefaultRunDir(scenario.name) : fs::absolute(out_arg);
    run_dir = run_dir.lexically_normal();
    fs::create_directories(run_dir);
    const fs::path copy = run_dir / "scenario.yaml";
    if (!fs::exists(copy) || !fs::equivalent(copy, scenario_file))
      fs::copy_file(scenario_file, copy, fs::copy_options::overwrite_existing);
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: run folder " << run_dir.string() << ": " << e.what() << "\n";
    return kExitBadInput;
  }

  struct sigaction action {};
  action.sa_handler = OnInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  const std::string domain_text = std::to_string(domain);
  const std::string out_text = run_dir.string();
  std::optional<Launcher> launcher;
  try {
    launcher.emplace(scenario, run_dir, quiet);
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitBadInput;
  }
  Child referee;
  referee.name = "referee";
  referee.argv = {referee_bin.string(),
                  "--scenario",
                  scenario_file.string(),
                  "--domain",
                  domain_text,
                  "--out",
                  out_text};
  if (quiet) referee.output_path = (run_dir / "referee.log").string();
  launcher->Add(referee);
  for (int k = 0; k < scenario.num_drones(); ++k) {
    Child drone;
    drone.drone = k;
    drone.name = "drone_" + std::to_string(k);
    const bool evader = k == scenario.evader_id();
    drone.argv = {agent_bin.string(),
                  "--id",
                  std::to_string(k),
                  "--role",
                  evader ? "evader" : "pursuer",
                  "--scenario",
                  scenario_file.string(),
                  "--domain",
                  domain_text,
                  "--out",
                  out_text};
    drone.output_path = (run_dir / (drone.name + ".log")).string();
    const auto& delays = scenario.launch.start_delay_s;
    if (static_cast<std::size_t>(k) < delays.size())
      drone.start_delay_s = delays[static_cast<std::size_t>(k)];
    launcher->Add(drone);
  }
  if (!quiet)
    std::cerr << "sprr_launch: scenario " << scenario.name << ", " << scenario.num_drones()
              << " drones, domain " << domain << ", run folder " << out_text << "\n";

  launcher->Run();
  launcher->CleanSharedMemoryIfNeeded();

  RunSummaryView view;
  try {
    view = sprr::agents::WriteRunSummary(out_text, scenario, domain, launcher->Outcomes(),
                                         launcher->Faults());
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitCrashed;
  }
  PrintTable(view, scenario, run_dir, domain);
  if (view.crashed_processes > 0) return kExitCrashed;
  return view.captured ? kExitCaptured : kExitNotCaptured;
}
