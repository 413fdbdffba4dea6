#include "sprr/agents/launch/launcher.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <system_error>

#include "sprr/agents/config/cli.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/run_files.h"
#include "sprr/perception/kdtree.h"
#include "sprr/perception/map_io.h"
#include "sprr/perception/world.h"

namespace sprr::agents {
namespace {

int CeilDiv(int a, int b) { return (a + b - 1) / b; }

namespace fs = std::filesystem;

constexpr int kMinFreshDomain = 1;  ///< a fresh domain is in [1, 200]
constexpr int kFreshDomainCount = 200;
constexpr double kPollPeriodS = 0.01;    ///< reaping and scheduling period
constexpr double kTermToKillS = 3.0;     ///< SIGTERM, then SIGKILL this much later
constexpr double kSafetyMarginS = 60.0;  ///< the overall timeout beyond peer_wait_s + t_limit_s
constexpr double kShmCleanTimeoutS = 30.0;
constexpr int kExecFailedCode = 127;

constexpr const char* kAgentBinary = "sprr_agent";
constexpr const char* kRefereeBinary = "sprr_referee";
/// deploy/security/make-pki.sh, copied next to the binaries by the build.
constexpr const char* kMakePkiScript = "sprr-make-pki.sh";
constexpr const char* kDiscoveryServerBinary = "fast-discovery-server";

std::string SignalName(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  return abbrev != nullptr ? std::string("SIG") + abbrev : "signal " + std::to_string(sig);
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

int FaultSignal(FaultEvent::Action action) {
  switch (action) {
    case FaultEvent::Action::kKill:
      return SIGKILL;
    case FaultEvent::Action::kStop:
      return SIGSTOP;
    case FaultEvent::Action::kResume:
      return SIGCONT;
    case FaultEvent::Action::kHangPlanner:  // sprr_agent's InstallPlannerFaultHandlers
      return kHangPlannerSignal;
    case FaultEvent::Action::kReleasePlanner:
      return kReleasePlannerSignal;
    case FaultEvent::Action::kRestart:      // a new process (Launcher::RestartChild)
    case FaultEvent::Action::kClockOffset:  // the drone's command line (PlanChildren)
    case FaultEvent::Action::kCut:          // the network (HostNetwork)
    case FaultEvent::Action::kPartition:
    case FaultEvent::Action::kLoss:
      break;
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

/// `fastdds shm clean` (if on PATH) when any process died by a signal: a killed Fast DDS
/// participant leaves its shared-memory segments and locks in /dev/shm.
void CleanSharedMemoryIfNeeded(const std::vector<ProcessOutcome>& outcomes,
                               const fs::path& run_dir) {
  const bool any_signalled = std::any_of(outcomes.begin(), outcomes.end(),
                                         [](const ProcessOutcome& o) { return !o.exited; });
  if (!any_signalled) return;
  const std::optional<fs::path> fastdds = FindOnPath("fastdds");
  if (!fastdds) return;
  SystemProcesses system;
  const pid_t pid = system.Spawn({fastdds->string(), "shm", "clean"},
                                 (run_dir / "shm_clean.log").string(), false);
  if (pid < 0) return;
  SystemClock clock;
  const std::int64_t deadline_ns = clock.NowNs() + SecondsToNs(kShmCleanTimeoutS);
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (clock.NowNs() > deadline_ns) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      break;
    }
    clock.SleepForS(kPollPeriodS);
  }
}

void PrintTable(const RunSummaryView& v, const Scenario& scenario, const fs::path& run_dir,
                int domain) {
  const double r_s = scenario.mission.r_safe_m;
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
  out << "  missed deadlines        control " << v.missed_control;
  if (v.missed_control_together > 0) {
    out << " (" << v.missed_control_together;
    if (v.missed_control_timed < v.missed_control)
      out << " of the " << v.missed_control_timed << " timed";
    out << " with a quarter of the team late at once)";
  }
  out << ", state " << v.missed_state << ", replan " << v.missed_replan << " (control p99 late "
      << Fixed(v.control_p99_late_ms, 2, " ms") << "; control loop SCHED_FIFO on "
      << v.realtime_drones << " of " << v.cpu_percent_by_drone.size() << " drones, planner on "
      << v.realtime_planner_drones << ", pinned " << v.pinned_drones;
  if (v.pinned_drones > 0) out << " on " << v.tick_phases << " tick phases";
  if (v.latency_bound_drones > 0)
    out << ", idle wake-ups bounded to " << v.cpu_latency_us << " us by " << v.latency_bound_drones;
  out << ")";
  if (v.log_waits > 0) out << "; " << v.log_waits << " log writes waited for the disk";
  out << "\n";
  out << "  CPU per drone           mean " << Fixed(v.mean_cpu_percent, 1, " %") << " (";
  for (std::size_t k = 0; k < v.cpu_percent_by_drone.size(); ++k)
    out << (k == 0 ? "" : ", ") << k << ": " << Fixed(v.cpu_percent_by_drone[k], 1);
  out << ")\n";
  if (v.cpu_by_thread_drones > 0) {
    const CpuByThread& m = v.mean_cpu_by_thread;
    out << "  CPU by thread, mean     control " << Fixed(m.control, 2) << " (vehicle model "
        << Fixed(m.vehicle_model, 2) << "), planner " << Fixed(m.planner, 2) << ", send "
        << Fixed(m.send, 2) << ", middleware " << Fixed(m.middleware, 2) << ", logs "
        << Fixed(m.logs, 2, " %") << "; without the vehicle model "
        << Fixed(v.mean_cpu_without_vehicle_percent, 2, " %") << "\n";
  }
  out << "  crashed processes       " << v.crashed_processes;
  if (!v.crashed_names.empty()) out << " (" << Join(v.crashed_names) << ")";
  out << "\n";
  if (!v.no_verdict_names.empty())
    out << "  ended without verdict   " << Join(v.no_verdict_names)
        << " (exit 3: never heard the referee; 4: refused, clock off)\n";
  if (!v.missing_files.empty())
    out << "  missing files           " << Join(v.missing_files) << "\n";
  out << "  run folder              " << run_dir.string() << "\n";
  std::cout << out.str() << std::flush;
}

/// What the scenario needs that this machine lacks, as one sentence; empty when nothing.
std::string MissingTools(const Scenario& scenario) {
  std::vector<std::string> missing;
  if (!scenario.hosts.empty() && !FindOnPath("ip")) missing.emplace_back("ip (iproute2)");
  const bool nft = std::any_of(
      scenario.launch.faults.begin(), scenario.launch.faults.end(), [](const FaultEvent& f) {
        return f.action == FaultEvent::Action::kPartition || f.action == FaultEvent::Action::kLoss;
      });
  if (nft && !FindOnPath("nft")) missing.emplace_back("nft (nftables, for partition and loss)");
  if (scenario.network.discovery == NetworkConfig::Discovery::kServer &&
      !FindOnPath(kDiscoveryServerBinary))
    missing.emplace_back(std::string(kDiscoveryServerBinary) + " (fastdds-tools)");
  if (missing.empty()) return "";
  return "this run needs " + Join(missing) + ", not found on PATH (deploy/install-deps.sh)";
}

/// Writes `text` to `path` (a file of the run folder); throws naming the file if it cannot.
void WriteRunFile(const fs::path& path, const std::string& text) {
  std::ofstream file(path);
  file << text;
  if (!file) throw std::runtime_error(path.string() + ": cannot write");
}

/// The run's discovery servers as a client must name them (hosts.json, external.json): each
/// one's name, address, UDP port and GUID prefix. Empty with peer discovery.
nlohmann::json DiscoveryServersJson(const Scenario& scenario, int domain_id) {
  nlohmann::json servers = nlohmann::json::array();
  const NetworkConfig& net = scenario.network;
  if (net.discovery != NetworkConfig::Discovery::kServer) return servers;
  for (int k = 0; k < net.discovery_servers; ++k) {
    // where PlanChildren starts the server
    const NetworkConfig own = NetworkFor(scenario, DiscoveryMember(k));
    servers.push_back({{"name", MemberName(DiscoveryMember(k))},
                       {"address", own.DiscoveryAddress(k)},
                       {"port", own.DiscoveryPort(domain_id, k)},
                       {"guid_prefix", DiscoveryServerGuidPrefix(k)}});
  }
  return servers;
}

/// run_dir/hosts.json: each host's namespace, address, processes and the network settings its
/// processes use (NetworkFor), and the discovery servers, for whoever reads the run later.
void WriteHostsFile(const Scenario& scenario, const HostNetwork& hosts, int domain_id,
                    const fs::path& run_dir) {
  nlohmann::json list = nlohmann::json::array();
  for (const HostConfig& h : scenario.hosts) {
    const int member = h.referee              ? kRefereeMember
                       : !h.discovery.empty() ? DiscoveryMember(h.discovery.front())
                       : h.drones.empty()     ? kRefereeMember
                                              : h.drones.front();
    const NetworkConfig net = NetworkFor(scenario, member);
    std::vector<std::string> servers;
    for (int k : h.discovery) servers.push_back(MemberName(DiscoveryMember(k)));
    list.push_back({{"name", h.name},
                    {"namespace", hosts.NamespaceOf(h.name)},
                    {"address", h.address},
                    {"referee", h.referee},
                    {"discovery", servers},
                    {"drones", h.drones},
                    {"interface", net.interface},
                    {"initial_peers", net.initial_peers}});
  }
  const nlohmann::json doc = {{"switch", hosts.SwitchNamespace()},
                              {"hosts", list},
                              {"discovery_servers", DiscoveryServersJson(scenario, domain_id)}};
  WriteRunFile(run_dir / "hosts.json", doc.dump(2) + "\n");
}

/// A Fast DDS XML durationType: <sec>S</sec><nanosec>N</nanosec>.
std::string XmlDuration(double seconds) {
  const std::int64_t ns = SecondsToNs(seconds);
  return "<sec>" + std::to_string(ns / 1'000'000'000) + "</sec><nanosec>" +
         std::to_string(ns % 1'000'000'000) + "</nanosec>";
}

ProcessOutcome OutcomeOf(const Child& c) {
  ProcessOutcome o;
  o.name = c.name;
  o.drone = c.drone;
  o.pid = static_cast<int>(c.pid);
  o.exited = WIFEXITED(c.status);
  o.exit_code = o.exited ? WEXITSTATUS(c.status) : 0;
  o.signal = WIFSIGNALED(c.status) ? WTERMSIG(c.status) : 0;
  o.expected = !o.exited && o.signal == SIGKILL && c.killed_by_fault;
  o.forced_by_launcher = c.forced_by_launcher;
  o.stopped_at_end = c.stopped_at_end && !c.forced_by_launcher;
  return o;
}

}  // namespace

std::string DiscoveryProfileFile(int k) { return MemberName(DiscoveryMember(k)) + ".xml"; }

std::string DiscoveryServerProfile(const Scenario& scenario, int k) {
  const std::string address = NetworkFor(scenario, DiscoveryMember(k)).interface;
  std::ostringstream xml;
  xml << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<!-- sprr_launch: discovery server " << k << " of this run (fast-discovery-server -i "
      << k << " -x) -->\n"
      << "<dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\">\n"
      << "  <profiles>\n"
      << "    <transport_descriptors>\n"
      << "      <transport_descriptor>\n"
      << "        <transport_id>sprr_udp</transport_id>\n"
      << "        <type>UDPv4</type>\n";
  if (!address.empty()) {
    xml << "        <interfaceWhiteList>\n"
        << "          <address>" << address << "</address>\n"
        << "        </interfaceWhiteList>\n";
  }
  xml << "      </transport_descriptor>\n"
      << "    </transport_descriptors>\n"
      << "    <participant profile_name=\"sprr_discovery_server\" is_default_profile=\"true\">\n"
      << "      <rtps>\n"
      << "        <useBuiltinTransports>false</useBuiltinTransports>\n"
      << "        <userTransports>\n"
      << "          <transport_id>sprr_udp</transport_id>\n"
      << "        </userTransports>\n"
      << "        <builtin>\n"
      << "          <discovery_config>\n"
      << "            <discoveryProtocol>SERVER</discoveryProtocol>\n"
      // The team's lease, not Fast DDS's 20 s. With 20 s, a server started again 5 s after its
      // death let no late drone in in 4 runs of 9; with the team's, one started again a lease
      // or more after its death did in every run (README, Multi-host runs). Our reading of
      // Fast DDS 2.9: a client drops the dead server within the lease, and
      // PDPClient::removeRemoteEndpoints then restarts its pings, so the server started again
      // is matched afresh.
      << "            <leaseDuration>" << XmlDuration(scenario.network.participant_lease_s)
      << "</leaseDuration>\n"
      << "            <leaseAnnouncement>" << XmlDuration(scenario.network.announcement_period_s)
      << "</leaseAnnouncement>\n"
      << "          </discovery_config>\n"
      << "        </builtin>\n"
      << "      </rtps>\n"
      << "    </participant>\n"
      << "  </profiles>\n"
      << "</dds>\n";
  return xml.str();
}

/// launch_events.csv: wall_ns,kind,drone,detail; drone is empty for the referee and for
/// launcher-wide events. Every line is flushed at once, so a killed launcher leaves a usable log.
class Launcher::EventLog {
 public:
  EventLog(const fs::path& path, Clock* clock)
      : file_(std::fopen(path.c_str(), "we")), clock_(clock) {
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
    std::fprintf(file_, "%lld,%s,%s,%s\n", static_cast<long long>(clock_->NowNs()), kind.c_str(),
                 drone_field.c_str(), detail.c_str());
    std::fflush(file_);
  }

 private:
  std::FILE* file_;
  Clock* clock_;
};

pid_t SystemProcesses::Spawn(const std::vector<std::string>& argv, const std::string& output_path,
                             bool append) {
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
  // The planner-fault signals stay blocked (pending) until sprr_agent has its handlers
  // (InstallPlannerFaultHandlers): a hang_planner at at_s 0 must not kill a drone still starting.
  const sigset_t held = PlannerFaultSignals();
  sigprocmask(SIG_SETMASK, &held, nullptr);
  const int null_fd = open("/dev/null", O_RDONLY);
  if (null_fd >= 0) {
    dup2(null_fd, STDIN_FILENO);
    close(null_fd);
  }
  if (!output_path.empty()) {
    const int fd =
        open(output_path.c_str(), O_WRONLY | O_CREAT | (append ? O_APPEND : O_TRUNC), 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
  }
  execvp(args[0], args.data());
  const std::string message =
      std::string("sprr_launch: cannot run ") + args[0] + ": " + std::strerror(errno) + "\n";
  const ssize_t ignored = write(STDERR_FILENO, message.data(), message.size());
  static_cast<void>(ignored);
  _exit(kExecFailedCode);
}

int SystemProcesses::Signal(pid_t pid, int sig) { return kill(pid, sig); }

bool SystemProcesses::Reap(pid_t* pid, int* status) {
  *pid = waitpid(-1, status, WNOHANG);
  return *pid > 0;
}

Launcher::Launcher(const Scenario& scenario, fs::path run_dir, bool quiet,
                   ProcessControl* processes, Clock* clock, std::function<int()> interrupts)
    : scenario_(scenario),
      run_dir_(std::move(run_dir)),
      quiet_(quiet),
      processes_(processes),
      clock_(clock),
      interrupts_(std::move(interrupts)),
      log_(std::make_unique<EventLog>(run_dir_ / kLaunchEventsFile, clock)),
      escalate_at_s_(std::numeric_limits<double>::infinity()),
      services_kill_at_s_(std::numeric_limits<double>::infinity()) {}

Launcher::~Launcher() = default;

void Launcher::Add(Child child) { children_.push_back(std::move(child)); }

double Launcher::Elapsed() const { return NsToSeconds(clock_->NowNs() - t0_ns_); }

void Launcher::Run() {
  for (Child& c : children_)
    if (c.service) StartChild(c);
  const auto referee_it = std::find_if(children_.begin(), children_.end(),
                                       [](const Child& c) { return !c.service && c.drone < 0; });
  Child& referee = *referee_it;
  StartChild(referee);
  for (Child& c : children_)
    if (c.drone >= 0 && c.start_delay_s <= 0.0) StartChild(c);
  t0_ns_ = clock_->NowNs();
  pending_faults_.clear();
  const auto& faults = scenario_.launch.faults;
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const FaultEvent& f = faults[i];
    const int index = static_cast<int>(i);
    if (f.action != FaultEvent::Action::kClockOffset) {
      pending_faults_.push_back({f.at_s, f, index, false});
      if (f.IsNetwork()) pending_faults_.push_back({f.until_s, f, index, true});
      continue;
    }
    // Applied through the drone's command line from its start.
    log_->Write("fault_clock_offset", f.drone, Fixed(f.offset_ms, 1, " ms") + " from the start");
    RecordProcessFault(f, t0_ns_);
  }
  std::stable_sort(pending_faults_.begin(), pending_faults_.end(),
                   [](const Scheduled& a, const Scheduled& b) { return a.at_s < b.at_s; });
  const double safety_timeout_s =
      scenario_.mission.peer_wait_s + scenario_.mission.t_limit_s + kSafetyMarginS;

  int interrupts_seen = 0;
  while (true) {
    Reap();
    const double t = Elapsed();

    const int interrupts = interrupts_ ? interrupts_() : 0;
    if (interrupts > interrupts_seen) {
      interrupts_seen = interrupts;
      if (interrupts == 1) {
        log_->Write("interrupt", -1, "SIGINT forwarded to every live process");
        Say("interrupted: SIGINT forwarded; again to kill every process");
        SignalAll(SIGINT, nullptr, false);
        BeginShutdown(t);
      } else {
        log_->Write("interrupt", -1, "second interrupt: SIGKILL to every live process");
        Say("second interrupt: killing every process");
        SignalAll(SIGKILL, "forced_kill", true);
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
        log_->Write("interrupt", -1,
                    "safety timeout after " + Fixed(t, 1, " s") + ": SIGINT to every process");
        Say("safety timeout: SIGINT to every process");
        SignalAll(SIGINT, nullptr, false);
        BeginShutdown(t);
      }
    }
    if (stage_ == Stage::kRunning) {
      for (Child& c : children_)
        if (c.drone >= 0 && !c.started && !c.cancelled && t >= c.start_delay_s) StartChild(c);
    }
    ApplyDueFaults(t);  // after the mission only the ends of network faults remain
    Escalate(t);

    const bool all_done = std::all_of(children_.begin(), children_.end(), [](const Child& c) {
      return c.service || c.reaped || (!c.started && c.cancelled);
    });
    if (all_done && StopServices(t)) break;
    clock_->SleepForS(kPollPeriodS);
  }
}

std::vector<ProcessOutcome> Launcher::Outcomes() const {
  std::vector<ProcessOutcome> out = earlier_runs_;
  for (const Child& c : children_)
    if (c.reaped) out.push_back(OutcomeOf(c));
  return out;
}

void Launcher::Say(const std::string& line) const {
  if (!quiet_) std::cerr << "sprr_launch: " << line << std::endl;
}

void Launcher::StartChild(Child& c, bool append) {
  const pid_t pid = processes_->Spawn(c.argv, c.output_path, append);
  if (pid < 0) {
    // Could not even fork: recorded as an exit with the exec-failure code, so it counts as
    // a crash in the summary.
    log_->Write("exit", c.drone, c.name + ": fork failed: " + std::strerror(errno));
    c.started = c.reaped = true;
    c.status = kExecFailedCode << 8;  // as waitpid reports exit(127)
    return;
  }
  c.pid = pid;
  c.started = true;
  log_->Write("start", c.drone, c.name + " pid " + std::to_string(pid) + ": " + Join(c.argv));
  Say("started " + c.name + " (pid " + std::to_string(pid) + ")" +
      (c.output_path.empty() ? "" : ", log " + c.output_path));
}

void Launcher::RestartChild(Child& c, const FaultEvent& f, double t) {
  earlier_runs_.push_back(OutcomeOf(c));
  const Child fresh = {c.name, c.drone, c.argv, c.output_path, c.start_delay_s, c.service};
  c = fresh;
  const std::int64_t wall_ns = clock_->NowNs();
  StartChild(c, true);
  log_->Write("fault_restart", f.drone, c.name + " started again at " + Fixed(t, 3) + " s");
  Say("fault: " + c.name + " started again");
  RecordProcessFault(f, wall_ns);
}

void Launcher::RecordProcessFault(const FaultEvent& f, std::int64_t wall_ns) {
  FaultRecord record;
  record.wall_ns = wall_ns;
  record.drone = f.drone;
  record.action = ToString(f.action);
  applied_faults_.push_back(record);
}

Child* Launcher::Find(pid_t pid) {
  for (Child& c : children_)
    if (c.Live() && c.pid == pid) return &c;
  return nullptr;
}

void Launcher::Reap() {
  int status = 0;
  pid_t pid = 0;
  while (processes_->Reap(&pid, &status)) {
    Child* c = Find(pid);
    if (c == nullptr) continue;
    c->reaped = true;
    c->status = status;
    if (WIFEXITED(status)) {
      log_->Write("exit", c->drone, c->name + " code " + std::to_string(WEXITSTATUS(status)));
      Say(c->name + " exited with code " + std::to_string(WEXITSTATUS(status)));
    } else if (WIFSIGNALED(status)) {
      const int sig = WTERMSIG(status);
      const bool fault = sig == SIGKILL && c->killed_by_fault;
      const std::string detail =
          c->name + " " + SignalName(sig) + (fault ? " (scheduled fault)" : "");
      log_->Write("signalled", c->drone, detail);
      Say(detail);
    }
  }
}

void Launcher::SignalAll(int sig, const char* kind, bool forced) {
  for (Child& c : children_) {
    // Services run until the others have ended (StopServices); only a second Ctrl-C kills them.
    if (!c.Live() || (c.service && sig != SIGKILL)) continue;
    processes_->Signal(c.pid, sig);
    if (c.stopped_by_fault && sig != SIGKILL) processes_->Signal(c.pid, SIGCONT);
    if (forced) c.forced_by_launcher = true;
    if (kind != nullptr) log_->Write(kind, c.drone, c.name + " " + SignalName(sig));
  }
}

/// The mission is over (or being stopped): no more delayed starts or faults; escalation runs.
void Launcher::BeginShutdown(double t) {
  if (stage_ != Stage::kRunning) return;
  stage_ = Stage::kGrace;
  escalate_at_s_ = t + scenario_.launch.shutdown_grace_s;
  for (Child& c : children_) {
    if (c.started || c.cancelled) continue;
    c.cancelled = true;
    log_->Write("not_started", c.drone, c.name + ": the mission ended before its start delay");
  }
  // Faults not yet applied are moot; the end of an applied network fault still comes at its
  // time, so that the hosts it cut off can hear the verdict during the grace.
  for (const Scheduled& p : pending_faults_) {
    if (!p.undo)
      log_->Write(std::string("fault_") + ToString(p.fault.action),
                  p.fault.IsNetwork() ? -1 : p.fault.drone,
                  "skipped: the mission ended before at_s " + Fixed(p.at_s, 3));
  }
  pending_faults_.erase(std::remove_if(pending_faults_.begin(), pending_faults_.end(),
                                       [&](const Scheduled& p) {
                                         return !p.undo || network_applied_.count(p.index) == 0;
                                       }),
                        pending_faults_.end());
}

bool Launcher::StopServices(double t) {
  bool live = false;
  for (Child& c : children_) {
    if (!c.service || !c.Live()) continue;
    live = true;
    if (c.stopped_at_end) continue;
    processes_->Signal(c.pid, SIGINT);
    if (c.stopped_by_fault) processes_->Signal(c.pid, SIGCONT);  // a frozen one hears it
    c.stopped_at_end = true;
    log_->Write("stop_service", -1, c.name + " SIGINT: every other process has ended");
    services_kill_at_s_ = t + kTermToKillS;
  }
  if (live && t >= services_kill_at_s_) {
    for (Child& c : children_) {
      if (!c.service || !c.Live()) continue;
      processes_->Signal(c.pid, SIGKILL);
      c.forced_by_launcher = true;
      log_->Write("forced_kill", -1, c.name + " SIGKILL");
    }
    services_kill_at_s_ = std::numeric_limits<double>::infinity();
  }
  return !live;
}

void Launcher::Escalate(double t) {
  if (t < escalate_at_s_) return;
  if (stage_ == Stage::kGrace) {
    if (AnyLive()) Say("processes still running: SIGTERM");
    SignalAll(SIGTERM, "forced_term", true);
    stage_ = Stage::kTerminated;
    escalate_at_s_ = t + kTermToKillS;
  } else if (stage_ == Stage::kTerminated) {
    if (AnyLive()) Say("processes still running: SIGKILL");
    SignalAll(SIGKILL, "forced_kill", true);
    stage_ = Stage::kKilled;
    escalate_at_s_ = std::numeric_limits<double>::infinity();
  }
}

bool Launcher::AnyLive() const {
  return std::any_of(children_.begin(), children_.end(), [](const Child& c) { return c.Live(); });
}

void Launcher::ApplyDueFaults(double t) {
  while (!pending_faults_.empty() && pending_faults_.front().at_s <= t) {
    const Scheduled due = pending_faults_.front();
    pending_faults_.erase(pending_faults_.begin());
    if (due.fault.IsNetwork()) {
      ApplyNetworkFault(due, t);
      continue;
    }
    if (stage_ != Stage::kRunning) continue;
    const FaultEvent& f = due.fault;
    const std::string kind = std::string("fault_") + ToString(f.action);
    Child* target = nullptr;
    for (Child& c : children_)
      if (c.drone == f.drone) target = &c;  // a server's is its DiscoveryMember
    if (f.action == FaultEvent::Action::kRestart) {
      // The loader saw a kill before it; the server has ended once it is reaped.
      if (target != nullptr && target->Live() && target->killed_by_fault) {
        pending_faults_.insert(pending_faults_.begin(), due);  // the kill is not reaped yet
        return;
      }
      if (target != nullptr && target->reaped)  // (a service is started before any fault)
        RestartChild(*target, f, t);
      else
        log_->Write(kind, f.drone, "skipped: '" + MemberName(f.drone) + "' is still running");
      continue;
    }
    if (target == nullptr || !target->Live()) {
      log_->Write(kind, f.drone,
                  IsDiscoveryMember(f.drone)
                      ? "skipped: the discovery server '" + MemberName(f.drone) + "' is not running"
                      : std::string("skipped: the drone is not running"));
      continue;
    }
    const int sig = FaultSignal(f.action);
    const std::int64_t wall_ns = clock_->NowNs();
    if (processes_->Signal(target->pid, sig) != 0) {
      log_->Write(kind, f.drone, std::string("failed: ") + std::strerror(errno));
      continue;
    }
    if (f.action == FaultEvent::Action::kKill) target->killed_by_fault = true;
    if (f.action == FaultEvent::Action::kStop) target->stopped_by_fault = true;
    if (f.action == FaultEvent::Action::kResume) target->stopped_by_fault = false;
    log_->Write(kind, f.drone, target->name + " " + SignalName(sig) + " at " + Fixed(t, 3) + " s");
    Say("fault: " + SignalName(sig) + " to " + target->name);
    RecordProcessFault(f, wall_ns);
  }
}

void Launcher::ApplyNetworkFault(const Scheduled& due, double t) {
  const FaultEvent& f = due.fault;
  const std::string kind = std::string("fault_") + ToString(f.action) + (due.undo ? "_end" : "");
  if (network_ == nullptr) {
    log_->Write(kind, -1, "skipped: this run has no hosts");
    return;
  }
  if (due.undo && network_applied_.count(due.index) == 0) return;  // its apply failed
  const std::int64_t wall_ns = clock_->NowNs();
  std::string detail;
  try {
    detail = due.undo ? network_->Undo(f, due.index) : network_->Apply(f, due.index);
  } catch (const std::exception& e) {
    log_->Write(kind, -1, std::string("failed: ") + e.what());
    Say(kind + " failed: " + e.what());
    return;
  }
  if (due.undo)
    network_applied_.erase(due.index);
  else
    network_applied_.insert(due.index);
  log_->Write(kind, -1, detail + " at " + Fixed(t, 3) + " s");
  Say("fault: " + detail);
  FaultRecord record;
  record.wall_ns = wall_ns;
  record.drone = FaultRecord::kNetworkFault;
  record.action = std::string(ToString(f.action)) + (due.undo ? "_end" : "");
  record.hosts = f.hosts;
  record.side = DronesOnHosts(scenario_, f.hosts);
  record.undo = due.undo;
  record.detail = detail;
  applied_faults_.push_back(record);
}

double GroupTickPhase(int drone, int num_drones, int num_cpus, int group) {
  // Fewer drones than CPUs: the phases spread over the cores in use, not over every CPU.
  const int cores = std::min(num_cpus, num_drones);
  const int groups_per_core = CeilDiv(CeilDiv(num_drones, cores), group);
  const int g = (drone / num_cpus) / group;
  return static_cast<double>(g * cores + drone % num_cpus) /
         static_cast<double>(groups_per_core * cores);
}

int AutoTickGroup(int drones, int cores) {
  const int per_core = CeilDiv(std::max(drones, 1), std::max(cores, 1));
  if (per_core <= kOwnPhaseDronesPerCore) return 1;
  return CeilDiv(per_core, CeilDiv(per_core, kMaxAutoTickGroup));
}

int LocalDrones(const Scenario& scenario) {
  int drones = 0;
  for (int k = 0; k < scenario.num_drones(); ++k) drones += scenario.IsExternal(k) ? 0 : 1;
  return drones;
}

std::string DiscoveryServersNote(const Scenario& scenario) {
  const NetworkConfig& net = scenario.network;
  if (net.discovery != NetworkConfig::Discovery::kServer || net.discovery_servers < 2) return "";
  const HostConfig* first = HostOf(scenario, DiscoveryMember(0));
  if (first == nullptr || first != HostOf(scenario, DiscoveryMember(1))) return "";
  return "sprr_launch: discovery and discovery2 both run on host '" + first->name +
         "': losing that host loses both (give discovery2 another host)";
}

int ControlPriorityFor(const Scenario& scenario, int asked, int cores, bool quiet) {
  if (asked >= 0) return asked;
  const int drones = LocalDrones(scenario);
  cores = std::max(1, cores);
  const bool server = scenario.network.discovery == NetworkConfig::Discovery::kServer;
  const int per_core = server ? kMaxRealtimeDronesPerCoreWithServer : kMaxRealtimeDronesPerCore;
  if (drones <= per_core * cores) return -1;
  if (!quiet) {
    std::cout << "sprr_launch: " << drones << " drones on " << cores
              << " cores: control loops normally scheduled (--control-priority N makes them "
                 "real time: fewer missed ticks, but ";
    if (server)
      std::cout << "more than " << per_core << " drones a core were never measured";
    else
      std::cout << "with peer discovery Fast DDS aborted in 2 of 54 such runs at 32 drones on 2 "
                   "cores; network.discovery: server allows "
                << kMaxRealtimeDronesPerCoreWithServer << " a core";
    std::cout << "; README, Large swarms)\n";
  }
  return 0;
}

std::vector<Child> PlanChildren(const Scenario& scenario, const fs::path& scenario_file,
                                const fs::path& bin_dir, const fs::path& run_dir, int domain,
                                bool quiet, const HostNetwork* hosts, const fs::path& pki) {
  const auto inside = [&](int member, std::vector<std::string> argv) {
    if (!pki.empty() && !IsDiscoveryMember(member)) {
      const HostConfig* host = scenario.hosts.empty() ? nullptr : HostOf(scenario, member);
      argv.insert(argv.end(), {"--pki", host != nullptr ? (pki / "hosts" / host->name).string()
                                                        : pki.string()});
    }
    if (hosts == nullptr) return argv;
    std::vector<std::string> out = hosts->ExecPrefix(member);
    out.insert(out.end(), argv.begin(), argv.end());
    return out;
  };
  // What every process of the run is told: the same scenario, domain and run folder.
  const std::vector<std::string> common = {"--scenario", scenario_file.string(),
                                           "--domain",   std::to_string(domain),
                                           "--out",      run_dir.string()};
  std::vector<Child> children;
  const NetworkConfig& net = scenario.network;
  const int servers =
      net.discovery == NetworkConfig::Discovery::kServer ? net.discovery_servers : 0;
  const std::optional<fs::path> server_program =
      servers > 0 ? FindOnPath(kDiscoveryServerBinary) : std::nullopt;
  for (int k = 0; k < servers; ++k) {
    const int member = DiscoveryMember(k);
    const NetworkConfig own = NetworkFor(scenario, member);
    Child server;
    server.name = MemberName(member);
    server.drone = member;
    server.service = true;
    server.argv =
        inside(member, {server_program ? server_program->string() : kDiscoveryServerBinary, "-i",
                        std::to_string(k), "-l", own.DiscoveryAddress(k), "-p",
                        std::to_string(own.DiscoveryPort(domain, k)), "-x",
                        (run_dir / DiscoveryProfileFile(k)).string()});
    server.output_path = (run_dir / (server.name + ".log")).string();
    children.push_back(server);
  }
  Child referee;
  referee.name = "referee";
  referee.argv = {(bin_dir / kRefereeBinary).string()};
  referee.argv.insert(referee.argv.end(), common.begin(), common.end());
  referee.argv = inside(kRefereeMember, referee.argv);
  if (quiet) referee.output_path = (run_dir / "referee.log").string();
  children.push_back(referee);
  for (int k = 0; k < scenario.num_drones(); ++k) {
    if (scenario.IsExternal(k)) continue;  // an outside process flies it (external.json)
    Child drone;
    drone.drone = k;
    drone.name = DroneName(k);
    drone.argv = {(bin_dir / kAgentBinary).string(), "--id", std::to_string(k), "--role",
                  k == scenario.evader_id() ? "evader" : "pursuer"};
    drone.argv.insert(drone.argv.end(), common.begin(), common.end());
    for (const FaultEvent& f : scenario.launch.faults)
      if (f.action == FaultEvent::Action::kClockOffset && f.drone == k)
        drone.argv.insert(drone.argv.end(), {"--clock-offset-ms", Fixed(f.offset_ms, 3)});
    drone.argv = inside(k, drone.argv);
    drone.output_path = (run_dir / DroneLogFile(k)).string();
    const auto& delays = scenario.launch.start_delay_s;
    if (static_cast<std::size_t>(k) < delays.size())
      drone.start_delay_s = delays[static_cast<std::size_t>(k)];
    children.push_back(drone);
  }
  return children;
}

fs::path PreparePki(const Scenario& scenario, const fs::path& given, const fs::path& run_dir,
                    const fs::path& make_pki, CommandRunner* commands) {
  const auto run = [&](const std::vector<std::string>& argv) {
    std::string output;
    if (commands->Run(argv, &output) != 0) {
      std::string line;
      for (const std::string& a : argv) line += (line.empty() ? "" : " ") + a;
      throw std::runtime_error("security: '" + line + "' failed: " + output);
    }
  };
  fs::path pki = given.empty() ? run_dir / "pki" : fs::absolute(given);
  if (given.empty()) {
    if (fs::exists(pki)) fs::remove_all(pki);  // a rerun into the same folder: new keys
    run({make_pki.string(), "--out", pki.string(), "--drones",
         std::to_string(scenario.num_drones())});
  }
  for (const HostConfig& h : scenario.hosts) {
    std::vector<std::string> members;
    if (h.referee) members.push_back(MemberName(kRefereeMember));
    for (const int drone : h.drones) members.push_back(MemberName(drone));
    if (members.empty()) continue;  // a host of the discovery server alone holds no keys
    std::vector<std::string> argv = {make_pki.string(), "--bundle", pki.string(), "--to",
                                     (pki / "hosts" / h.name).string()};
    argv.insert(argv.end(), members.begin(), members.end());
    run(argv);
  }
  return pki;
}

namespace {

/// `port` if some process of this host holds UDP port `port` (on any address), else nothing
/// (also when a socket cannot be had to tell: the run will say if it hears strangers).
std::optional<int> PortTaken(int port) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return std::nullopt;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  const bool taken = bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0 &&
                     errno == EADDRINUSE;
  close(fd);
  return taken ? std::optional<int>(port) : std::nullopt;
}

}  // namespace

int FreshDomain() {
  const auto seconds = static_cast<std::uint64_t>(std::time(nullptr));
  const auto pid = static_cast<std::uint64_t>(getpid());
  return kMinFreshDomain + static_cast<int>((pid * 7919u + seconds) % kFreshDomainCount);
}

std::optional<int> BusyDomainPort(int domain_id) {
  for (int pid = 0; pid < kPeerParticipantIds; ++pid) {
    for (int offset = 0; offset < 2; ++offset) {  // discovery, then user traffic
      if (const std::optional<int> port =
              PortTaken(MetatrafficUnicastPort(domain_id, pid) + offset))
        return port;
    }
  }
  // The discovery servers of the domain (network.discovery_port: auto) hold these.
  for (int k = 0; k < kMaxDiscoveryServers; ++k) {
    if (const std::optional<int> port = PortTaken(DiscoveryServerPort(domain_id) + k)) return port;
  }
  return std::nullopt;
}

int QuietDomain(int first, const std::function<std::optional<int>(int)>& busy_port) {
  for (int i = 0; i < kFreshDomainCount; ++i) {
    const int domain = kMinFreshDomain + (first - kMinFreshDomain + i) % kFreshDomainCount;
    if (!busy_port(domain)) return domain;
  }
  throw std::runtime_error("every DDS domain in " + std::to_string(kMinFreshDomain) + ".." +
                           std::to_string(kMinFreshDomain + kFreshDomainCount - 1) +
                           " is in use on this host; pass --domain");
}

void WriteExternalFile(const Scenario& scenario, const StartConfig& start,
                       const perception::World& world, int domain_id, const fs::path& run_dir,
                       const fs::path& pki) {
  using nlohmann::json;
  const auto point = [](const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); };
  const MissionConfig& m = scenario.mission;
  const NetworkConfig& net = scenario.network;
  // A map without obstacles has no points, and a PCD file must hold one: then there is none.
  const fs::path map = run_dir / kExternalMapFile;
  if (!world.points.empty()) perception::SavePcd(map.string(), world.points);
  json team = json::array();
  json drones = json::array();
  for (int k = 0; k < scenario.num_drones(); ++k) {
    const bool evader = k == scenario.evader_id();
    const Eigen::Vector3d& p0 = evader ? start.evader : start.pursuers[static_cast<std::size_t>(k)];
    // Every drone's start: a pursuer keeps to the bisector of its start and a teammate's until
    // the two have heard each other (CONTRACT.md, heard).
    team.push_back({{"id", k},
                    {"role", evader ? "evader" : "pursuer"},
                    {"external", scenario.IsExternal(k)},
                    {"start_m", point(p0)}});
    if (!scenario.IsExternal(k)) continue;
    json d = {{"id", k},
              {"role", evader ? "evader" : "pursuer"},
              {"role_octet", evader ? 1 : 0},
              {"participant_id", DroneParticipantId(k)},
              {"partition", MemberName(k)},
              {"start_m", point(p0)}};
    if (scenario.security) d["security"] = {{"pki_dir", pki.string()}, {"member", MemberName(k)}};
    drones.push_back(d);
  }
  const json doc = {
      {"contract", "idl/CONTRACT.md"},
      {"scenario", scenario.name},
      {"domain_id", domain_id},
      {"network",
       {{"transport", "UDPv4 only (no shared memory)"},
        {"interface", net.interface},
        {"initial_peers", net.initial_peers},
        {"discovery", net.discovery == NetworkConfig::Discovery::kServer ? "server" : "peers"},
        {"discovery_servers", DiscoveryServersJson(scenario, domain_id)},
        {"peer_participant_ids", json::array({0, kPeerParticipantIds - 1})},
        {"metatraffic_unicast_port", "7400 + 250 domain_id + 10 + 2 participant_id"},
        {"participant_lease_s", net.participant_lease_s},
        {"announcement_period_s", net.announcement_period_s},
        {"state_liveliness", "MANUAL_BY_TOPIC"},
        {"state_liveliness_lease_s", net.liveliness_lease_s},
        {"state_multicast",
         net.state_multicast.empty() ? json(nullptr) : json(net.state_multicast)}}},
      {"security", scenario.security},
      {"world",
       {{"min_m", point(scenario.world.bounds.min)},
        {"max_m", point(scenario.world.bounds.max)},
        {"map_pcd", world.points.empty() ? json(nullptr) : json(map.string())}}},
      {"limits",
       {{"v_max_mps", m.v_max_mps},
        {"a_max_mps2", m.a_max_mps2},
        {"r_capture_m", m.r_capture_m},
        {"r_safe_m", m.r_safe_m},
        {"t_limit_s", m.t_limit_s}}},
      {"rates", {{"state_hz", m.state_rate_hz}}},
      {"peers", {{"wait_s", m.peer_wait_s}, {"lost_after_s", m.peer_lost_after_s}}},
      {"team", team},
      {"external", drones}};
  WriteRunFile(run_dir / kExternalFile, doc.dump(2) + "\n");
}

int LaunchRun(const LaunchArgs& args) {
  Scenario scenario;
  try {
    scenario = LoadScenario(args.scenario);
  } catch (const ScenarioError& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << args.scenario << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  // Everything the processes will load, loaded and checked once before any starts: a bad map,
  // start or airframe is then one line and exit 2, not processes crashing one by one with the
  // reason only in a drone's log.
  perception::World world;
  StartConfig start;
  try {
    world = LoadScenarioMap(scenario);
    const perception::KdTree tree(world.points);
    start = ScenarioStart(scenario, world, tree);
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitBadInput;
  }

  const fs::path bin_dir = args.bin_dir.empty() ? OwnFolder() : fs::absolute(args.bin_dir);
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

  // A domain of our choosing is one nobody on this host uses; one the user chose is theirs, but
  // a busy one is said (another run's samples would be dropped by the hundred).
  int domain = args.domain >= 0 ? args.domain : scenario.network.domain_id;
  const bool fresh_domain = domain < 0;
  if (fresh_domain) {
    try {
      domain = QuietDomain(FreshDomain(), BusyDomainPort);
    } catch (const std::exception& e) {
      std::cerr << "sprr_launch: " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  // A server on a port another process holds could not start, and the drones would join
  // whatever server holds it (one of another run relays them to that run). The hosts of a
  // multi-host run are namespaces of their own, whose ports nobody else holds.
  const NetworkConfig& net = scenario.network;
  const int servers = net.discovery == NetworkConfig::Discovery::kServer && scenario.hosts.empty()
                          ? net.discovery_servers
                          : 0;
  for (int k = 0; k < servers; ++k) {
    if (!PortTaken(net.DiscoveryPort(domain, k))) continue;
    std::cerr << "sprr_launch: " << scenario.source_path << ": network.discovery_port: UDP port "
              << net.DiscoveryPort(domain, k) << " of the discovery server '"
              << MemberName(DiscoveryMember(k)) << "'"
              << " is in use on this host (another run's server?); "
              << (net.discovery_port == NetworkConfig::kAutoDiscoveryPort ? "pass another --domain"
                  : servers > 1 ? "set discovery_port: auto (each domain its own) or a port "
                                  "that is free with the next one"
                                : "set discovery_port: auto (each domain its own) or a free port")
              << "\n";
    return kExitBadInput;
  }
  if (!fresh_domain) {
    if (const std::optional<int> port = BusyDomainPort(domain)) {
      std::cerr << "sprr_launch: warning: DDS domain " << domain
                << " is in use on this host (UDP port " << *port
                << " is bound): another run's samples will arrive and be dropped; use "
                   "network.domain_id: auto or another --domain\n";
    }
  }
  const fs::path scenario_file = fs::absolute(args.scenario).lexically_normal();
  fs::path run_dir;
  try {
    run_dir = args.out.empty() ? DefaultRunDir(scenario.name) : fs::absolute(args.out);
    run_dir = run_dir.lexically_normal();
    fs::create_directories(run_dir);
    const fs::path copy = run_dir / kScenarioCopyFile;
    if (!fs::exists(copy) || !fs::equivalent(copy, scenario_file))
      fs::copy_file(scenario_file, copy, fs::copy_options::overwrite_existing);
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: run folder " << run_dir.string() << ": " << e.what() << "\n";
    return kExitBadInput;
  }

  if (!args.pki.empty() && !scenario.security) {
    std::cerr << "sprr_launch: --pki " << args.pki << ": security is off in "
              << scenario.source_path << " (set security: on to use it)\n";
    return kExitBadInput;
  }
  if (const std::string missing = MissingTools(scenario); !missing.empty()) {
    std::cerr << "sprr_launch: " << scenario.source_path << ": " << missing << "\n";
    return kExitBadInput;
  }

  const std::string out_text = run_dir.string();
  SystemProcesses processes;
  SystemClock clock;
  SystemCommands commands;
  std::optional<HostNetwork> hosts;
  std::optional<Launcher> launcher;
  try {
    launcher.emplace(scenario, run_dir, args.quiet, &processes, &clock);
    if (!scenario.hosts.empty()) {
      hosts.emplace(scenario, &commands, "sprr" + std::to_string(getpid()));
      hosts->Up();
      launcher->SetNetwork(&*hosts);
      WriteHostsFile(scenario, *hosts, domain, run_dir);
      if (!args.quiet)
        std::cerr << "sprr_launch: " << scenario.hosts.size() << " hosts on the switch "
                  << hosts->SwitchNamespace() << " (run_dir/hosts.json)\n";
    }
    if (scenario.network.discovery == NetworkConfig::Discovery::kServer) {
      for (int k = 0; k < scenario.network.discovery_servers; ++k)
        WriteRunFile(run_dir / DiscoveryProfileFile(k), DiscoveryServerProfile(scenario, k));
    }
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    if (!scenario.hosts.empty() && geteuid() != 0)
      std::cerr << "sprr_launch: " << scenario.source_path
                << ": hosts: a multi-host run makes network namespaces, which needs root\n";
    return kExitBadInput;
  }
  fs::path pki;
  if (scenario.security) {
    try {
      pki = PreparePki(scenario, args.pki, run_dir, bin_dir / kMakePkiScript, &commands);
    } catch (const std::exception& e) {
      std::cerr << "sprr_launch: " << e.what() << "\n";
      if (hosts) hosts->Down();
      return kExitBadInput;
    }
  }
  // The CPUs this process may use, the ones its drones are pinned to (under taskset, fewer
  // than the machine's).
  const std::vector<int> cpus = AllowedCpus();
  const int cores = std::max(1, static_cast<int>(cpus.size()));
  const int control_priority =
      ControlPriorityFor(scenario, args.control_priority, cores, args.quiet);
  if (const std::string note = DiscoveryServersNote(scenario); !note.empty() && !args.quiet)
    std::cout << note << "\n";
  // Real-time control loops pinned, one drone to a core in turn: otherwise the scheduler
  // moves them between cores to run each at once, and on a virtual machine every move is an
  // interrupt to the other core (16 pursuers on 2 cores: 2.8 % of a core a drone, not 3.1).
  // And they tick in groups of --tick-group a core (GroupTickPhase): a core wakes once a tick
  // for each group, not for each drone.
  const bool pin = args.pin == LaunchArgs::Pin::kOn ||
                   (args.pin == LaunchArgs::Pin::kAuto && control_priority != 0);
  const int tick_group = args.tick_group == kAutoTickGroup
                             ? AutoTickGroup(LocalDrones(scenario), cores)
                             : args.tick_group;
  for (Child& c : PlanChildren(scenario, scenario_file, bin_dir, run_dir, domain, args.quiet,
                               hosts ? &*hosts : nullptr, pki)) {
    if (c.drone >= 0 && control_priority >= 0)
      c.argv.insert(c.argv.end(), {"--control-priority", std::to_string(control_priority)});
    if (c.drone >= 0 && args.cpu_latency_us >= 0)
      c.argv.insert(c.argv.end(), {"--cpu-latency-us", std::to_string(args.cpu_latency_us)});
    if (c.drone >= 0 && pin && !cpus.empty()) {
      const std::size_t core = static_cast<std::size_t>(c.drone) % cpus.size();
      c.argv.insert(c.argv.end(), {"--cpu", std::to_string(cpus[core])});
      c.argv.insert(c.argv.end(),
                    {"--tick-phase",
                     std::to_string(GroupTickPhase(c.drone, scenario.num_drones(),
                                                   static_cast<int>(cpus.size()), tick_group))});
    }
    launcher->Add(std::move(c));
  }
  if (!scenario.external.empty()) {
    try {
      WriteExternalFile(scenario, start, world, domain, run_dir, pki);
    } catch (const std::exception& e) {
      std::cerr << "sprr_launch: " << e.what() << "\n";
      return kExitBadInput;
    }
    for (const int k : scenario.external) {
      const Eigen::Vector3d p =
          k == scenario.evader_id() ? start.evader : start.pursuers[static_cast<std::size_t>(k)];
      // Always said, --quiet or not: the outside program cannot join without it.
      std::cerr << "sprr_launch: drone " << k << " ("
                << (k == scenario.evader_id() ? "evader" : "pursuer")
                << ") is external: join within " << Fixed(scenario.mission.peer_wait_s, 0, " s")
                << " on DDS domain " << domain << " as participant " << DroneParticipantId(k)
                << ", partition " << MemberName(k) << ", from (" << Fixed(p.x(), 3) << ", "
                << Fixed(p.y(), 3) << ", " << Fixed(p.z(), 3) << ") m";
      // A client of the servers hears nobody else: without them it cannot join.
      for (const auto& server : DiscoveryServersJson(scenario, domain))
        std::cerr << ", through the discovery server " << server["address"].get<std::string>()
                  << ":" << server["port"].get<int>() << " ("
                  << server["guid_prefix"].get<std::string>() << ")";
      std::cerr << "; everything in " << (run_dir / kExternalFile).string()
                << " (idl/CONTRACT.md)\n";
    }
  }
  if (!args.quiet)
    std::cerr << "sprr_launch: scenario " << scenario.name << ", " << scenario.num_drones()
              << " drones, domain " << domain << ", run folder " << out_text << "\n";

  launcher->Run();
  if (hosts) {
    for (const std::string& failure : hosts->Down())
      std::cerr << "sprr_launch: cleaning up the hosts: " << failure << "\n";
  }
  CleanSharedMemoryIfNeeded(launcher->Outcomes(), run_dir);

  RunSummaryView view;
  try {
    view = WriteRunSummary(out_text, scenario, domain, launcher->Outcomes(), launcher->Faults());
  } catch (const std::exception& e) {
    std::cerr << "sprr_launch: " << e.what() << "\n";
    return kExitCrashed;
  }
  PrintTable(view, scenario, run_dir, domain);
  if (view.crashed_processes > 0) return kExitCrashed;
  return view.captured ? kExitCaptured : kExitNotCaptured;
}

}  // namespace sprr::agents
