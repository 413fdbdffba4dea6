#pragma once
// sprr_launch's work (DESIGN.md section 7): start the services (the discovery server), the
// referee and one sprr_agent per drone, each drone after its launch.start_delay_s, on this host
// or inside their hosts (host_network.h); apply launch.faults (kill = SIGKILL, stop = SIGSTOP,
// resume = SIGCONT; the network faults cut, partition and loss through NetworkFaults, each
// undone at its until_s, also during the grace) at at_s after the drones were started; stop the
// services once everything else has ended; forward Ctrl-C (once:
// SIGINT to every process; twice: SIGKILL); when the referee ends, give the drones
// launch.shutdown_grace_s to exit, then SIGTERM, then SIGKILL 3 s later (the same escalation
// follows Ctrl-C and the safety timeout, peers.wait_s + limits.t_limit_s + 60 s); reap every
// process; log all of it to launch_events.csv. The Launcher acts through ProcessControl and
// sleeps on a Clock, so its tests run it against fake processes on a ManualClock.

#include <sys/types.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/launch/host_network.h"
#include "sprr/agents/launch/run_summary.h"

namespace sprr::agents {

/// Exit codes of sprr_launch (besides kExitBadInput).
inline constexpr int kExitCaptured = 0;
inline constexpr int kExitNotCaptured = 1;
inline constexpr int kExitCrashed = 3;

/// What the launcher does to processes: the system's, or a test's fake ones.
class ProcessControl {
 public:
  virtual ~ProcessControl() = default;
  /// Starts argv (argv[0] the executable) with stdout and stderr into output_path (empty: the
  /// launcher's own), truncated or, with append, added to; returns its pid, or -1 (errno set)
  /// if it could not be started.
  virtual pid_t Spawn(const std::vector<std::string>& argv, const std::string& output_path,
                      bool append) = 0;
  /// Sends sig; 0 or -1 (errno set), as kill(2).
  virtual int Signal(pid_t pid, int sig) = 0;
  /// One process that has ended since the last call, without waiting: true with its pid and
  /// wait status (as waitpid reports it), false when none has.
  virtual bool Reap(pid_t* pid, int* status) = 0;
};

/// fork + execvp with the child in its own process group (a terminal's Ctrl-C reaches only the
/// launcher, which forwards it once), stdin from /dev/null, and SIGTERM if the launcher dies; an
/// exec failure exits the child with 127. Reap is waitpid(-1, WNOHANG).
class SystemProcesses final : public ProcessControl {
 public:
  pid_t Spawn(const std::vector<std::string>& argv, const std::string& output_path,
              bool append) override;
  int Signal(pid_t pid, int sig) override;
  bool Reap(pid_t* pid, int* status) override;
};

/// One process of a run.
struct Child {
  std::string name;  ///< "referee", "drone_<K>", "discovery" or "discovery2"
  int drone = -1;    ///< -1 for the referee, DiscoveryMember(k) for discovery server k
  std::vector<std::string> argv;
  std::string output_path;  ///< stdout+stderr go here; empty = the launcher's own
  double start_delay_s = 0.0;
  /// A service the others need (the discovery server): started first, stopped (SIGINT, then
  /// the usual escalation) once every other process has ended.
  bool service = false;

  pid_t pid = -1;
  bool started = false;
  bool cancelled = false;  ///< a delayed start that the end of the mission made moot
  bool reaped = false;
  int status = 0;
  bool stopped_by_fault = false;
  bool killed_by_fault = false;
  bool forced_by_launcher = false;  ///< got SIGTERM/SIGKILL for outliving the grace
  bool stopped_at_end = false;      ///< a service the launcher stopped at the end

  bool Live() const { return started && !reaped; }
};

class Launcher {
 public:
  /// Throws std::runtime_error naming launch_events.csv if it cannot be created. interrupts
  /// says how many Ctrl-Cs have arrived (StopSignals by default).
  Launcher(const Scenario& scenario, std::filesystem::path run_dir, bool quiet,
           ProcessControl* processes, Clock* clock, std::function<int()> interrupts = StopSignals);
  ~Launcher();
  Launcher(const Launcher&) = delete;
  Launcher& operator=(const Launcher&) = delete;

  /// Services, then the referee, then the drones by id.
  void Add(Child child);
  /// Where network faults (cut, partition, loss) go; without it they are logged as skipped.
  void SetNetwork(NetworkFaults* network) { network_ = network; }
  /// Runs every child to its end; returns when all started ones are reaped.
  void Run();

  /// Every process that has ended: a restarted server's earlier runs first, then the children.
  std::vector<ProcessOutcome> Outcomes() const;
  const std::vector<FaultRecord>& Faults() const { return applied_faults_; }

 private:
  enum class Stage { kRunning, kGrace, kTerminated, kKilled };
  /// A fault to apply, or a network fault to undo, at at_s.
  struct Scheduled {
    double at_s = 0.0;
    FaultEvent fault;
    int index = 0;  ///< in launch.faults
    bool undo = false;
  };
  class EventLog;
  void Say(const std::string& line) const;
  void StartChild(Child& c, bool append = false);
  /// The restart fault: c (a killed server) started again, its log appended to.
  void RestartChild(Child& c, const FaultEvent& f, double t);
  /// A fault of a drone or a server, applied at wall_ns, for the summary.
  void RecordProcessFault(const FaultEvent& f, std::int64_t wall_ns);
  Child* Find(pid_t pid);
  void Reap();
  /// Sends sig to every live child; a child the schedule froze also gets SIGCONT so that it
  /// can act on it. kind: the event to log per child, or null; forced: the launcher is ending
  /// children that outlived their time (they count as hung).
  void SignalAll(int sig, const char* kind, bool forced);
  void BeginShutdown(double t);
  void Escalate(double t);
  bool AnyLive() const;
  void ApplyDueFaults(double t);
  void ApplyNetworkFault(const Scheduled& s, double t);
  /// Stops the services once nothing else runs; true when they have ended too.
  bool StopServices(double t);
  double Elapsed() const;

  const Scenario& scenario_;
  std::filesystem::path run_dir_;
  bool quiet_;
  ProcessControl* processes_;
  Clock* clock_;
  std::function<int()> interrupts_;
  std::unique_ptr<EventLog> log_;
  std::vector<Child> children_;
  std::vector<ProcessOutcome> earlier_runs_;  ///< of restarted servers, as they ended
  NetworkFaults* network_ = nullptr;
  std::vector<Scheduled> pending_faults_;
  std::set<int> network_applied_;  ///< network faults applied and not yet undone
  std::vector<FaultRecord> applied_faults_;
  Stage stage_ = Stage::kRunning;
  std::int64_t t0_ns_ = 0;
  double escalate_at_s_;
  double services_kill_at_s_;
};

/// Discovery server k's Fast DDS profile in a run folder (network.discovery: server), which
/// sprr_launch writes before it starts the server (fast-discovery-server -x):
/// run_dir/<its MemberName>.xml, discovery.xml for the first.
std::string DiscoveryProfileFile(int k);
/// That profile: a SERVER on UDPv4 alone (no shared memory) and, when the server's
/// network.interface (NetworkFor) is an address, on that address only, as every participant of
/// ours. Without the address list the server answered a client on its own host at 127.0.0.1
/// (Fast DDS sends to one of its own addresses by the loopback one), where a client bound to the
/// host's address does not listen: the referee and drones beside the server were never
/// discovered. The servers are independent of each other (Fast DDS's "server redundancy"): each
/// knows the whole team because every process is a client of each.
std::string DiscoveryServerProfile(const Scenario& scenario, int k);

/// The processes of a run: the discovery servers (network.discovery: server; fast-discovery-server
/// from PATH with run_dir/DiscoveryProfileFile(k), its output in run_dir/<name>.log), the referee,
/// then drone 0..n (sprr_agent --id K --role ...), each with the scenario's start delay, its
/// output in run_dir/drone_<K>.log, and a clock_offset fault as its --clock-offset-ms. With
/// hosts, each command runs inside its host (hosts->ExecPrefix). With a PKI (a secured run), the
/// referee and every drone get --pki: the PKI itself on one host, with hosts the bundle of its
/// own host (PreparePki).
std::vector<Child> PlanChildren(const Scenario& scenario,
                                const std::filesystem::path& scenario_file,
                                const std::filesystem::path& bin_dir,
                                const std::filesystem::path& run_dir, int domain, bool quiet,
                                const HostNetwork* hosts = nullptr,
                                const std::filesystem::path& pki = {});

/// The PKI of a secured run: `given` when not empty (an existing one, e.g. for drones on
/// several machines), else a fresh one made in run_dir/pki by make_pki (make-pki.sh) for the
/// referee and every drone. With hosts, a bundle per host in <pki>/hosts/<name> holding only
/// that host's members' keys. Throws std::runtime_error naming the command that failed and
/// its output.
std::filesystem::path PreparePki(const Scenario& scenario, const std::filesystem::path& given,
                                 const std::filesystem::path& run_dir,
                                 const std::filesystem::path& make_pki, CommandRunner* commands);

/// Drones per core of this host above which sprr_launch runs the control loops normally
/// scheduled, with peer discovery (network.discovery: peers). On 2 cores: 17 drones with
/// SCHED_FIFO control loops missed 77-92 control ticks instead of 9,217. 32 drones (16 a core)
/// in real time, at 3-4 % of a core each, miss far fewer than normally scheduled (0-1,940 in tick
/// groups against 17,760-31,691), but in 2 of 54 such runs a drone aborted inside Fast DDS as the
/// team shut down (PDP.cpp:1140: a remote participant's lease check meeting that participant's
/// removal), as one did with an earlier build at 6 % a drone. Every participant checks the lease
/// of every other; real-time loops can hold the middleware's event thread inside that window.
inline constexpr int kMaxRealtimeDronesPerCore = 10;
/// The same limit with a discovery server (network.discovery: server): a client of the server
/// checks the server's lease alone (its peers' liveliness comes through the server), so a drone
/// has one such check to race a removal, not one per peer; 16 a core, the most measured: no abort
/// in 38 such runs of 32 drones on 2 cores (README, Large swarms).
inline constexpr int kMaxRealtimeDronesPerCoreWithServer = 16;
/// What sprr_launch says of a hosts: run whose two discovery servers share a host (losing that
/// host loses both, which a second server is there to survive); empty otherwise.
std::string DiscoveryServersNote(const Scenario& scenario);
/// The drones of `scenario` that run on this host (not the external ones).
int LocalDrones(const Scenario& scenario);
/// The --control-priority every drone of the scenario gets: `asked` if >= 0; else -1
/// (sprr_agent's default) unless more than kMaxRealtimeDronesPerCore drones per core of `cores`
/// (kMaxRealtimeDronesPerCoreWithServer with a discovery server) share this host, then 0
/// (normally scheduled), said on stdout unless quiet.
int ControlPriorityFor(const Scenario& scenario, int asked, int cores, bool quiet);

/// The tick phase (sprr_agent --tick-phase) of pinned drone `drone` of `num_drones`, drone k on
/// the (k mod num_cpus)-th CPU: a core's drones tick `group` at a time (the k-th of a core in
/// group k / group), every group of every core at its own phase, the groups evenly apart over the
/// period and the cores' interleaved. A core wakes once a tick for a group, not once for each
/// drone, and a group's last drone waits for group - 1 ticks ahead of it only. group >= the
/// drones of a core: all of a core's drones on one phase. Requires num_drones, num_cpus and
/// group >= 1 and drone in [0, num_drones).
double GroupTickPhase(int drone, int num_drones, int num_cpus, int group);

/// Under --tick-group auto, up to this many pinned drones a core each tick on their own phase;
/// more share phases. A wake-up of its own costs a drone more than the wait behind the others of
/// its group (tens of microseconds on a virtual machine): a bare 500 Hz loop with 20 us of work a
/// tick saves 0.15-0.5 % of a core in pairs from 3.5 a core up, nothing at 2.5 (README,
/// Deadlines).
inline constexpr int kOwnPhaseDronesPerCore = 3;
/// Under --tick-group auto, a core's pinned drones beyond kOwnPhaseDronesPerCore share the
/// fewest phases that hold at most this many each. On 2 cores, 16 pursuers (9 drones a core),
/// four runs of each interleaved: on one phase a core 2.73-3.65 % of a core a drone (mean 3.40),
/// in fours 3.38-3.98 (mean 3.67), in pairs 3.91-4.60 (mean 4.13); control ticks missed 0-9
/// whichever, nearly all with a quarter of the team late at once; a core's last drone done
/// 0.5-0.8 ms into its 2 ms tick at p99 against 0.25-0.28 ms in pairs. A bare loop as above, 32
/// of them: 1.45 % in eights against 1.74 % in pairs (README, Deadlines).
inline constexpr int kMaxAutoTickGroup = 9;
/// --tick-group auto.
inline constexpr int kAutoTickGroup = 0;
/// The tick group of `drones` pinned drones on `cores` cores under --tick-group auto: 1 (each
/// drone its own phase) up to kOwnPhaseDronesPerCore drones a core; else a core's drones over
/// the fewest phases of at most kMaxAutoTickGroup each, as evenly as whole groups go (9 drones a
/// core: one phase; 16: two of 8).
int AutoTickGroup(int drones, int cores);

/// sprr_launch's command line.
struct LaunchArgs {
  std::string scenario;
  std::string out;      ///< default runs/<name>-<YYYYmmdd-HHMMSS> under the current folder
  std::string bin_dir;  ///< default the folder of the running executable
  int domain = -1;      ///< default network.domain_id, else FreshDomain()
  bool quiet = false;
  /// security: on only: an existing PKI folder (make-pki.sh); default a fresh one in the run
  /// folder.
  std::string pki;
  /// >= 0: every drone's --control-priority (sprr_agent; 0 the normal scheduler); -1 leaves
  /// sprr_agent's default.
  int control_priority = -1;
  /// Each drone on one CPU of this host's (sprr_agent --cpu; drone k on the k-th modulo their
  /// number): kAuto while the control loops run real time, where it spares the scheduler's
  /// migrations of real-time threads between cores.
  enum class Pin : std::uint8_t { kAuto, kOn, kOff };
  Pin pin = Pin::kAuto;
  /// Pinned drones tick this many of a core at a time (GroupTickPhase): fewer wake-ups of a
  /// core, each group's later drones a little later. 1: each drone its own phase;
  /// kAutoTickGroup: AutoTickGroup of the drones on this host.
  int tick_group = kAutoTickGroup;
  /// >= 0: every drone's --cpu-latency-us (its cores poll instead of halting at 0: less CPU a
  /// drone, more of the host's stalls on a virtual machine; README, Deadlines); kNoCpuLatency:
  /// the kernel's own idle states.
  int cpu_latency_us = kNoCpuLatency;
};

/// The whole run: load and check everything the processes will load (a bad map, start or
/// airframe is one line and exit 2, not processes crashing one by one), find the binaries, make
/// the run folder (with a copy of the scenario), run the Launcher on the system's processes,
/// clean Fast DDS's shared memory after a killed process, write summary.json and print the
/// result table. Returns the exit code (kExitCaptured, kExitNotCaptured, kExitCrashed or
/// kExitBadInput).
int LaunchRun(const LaunchArgs& args);

/// A fresh DDS domain in [1, 200]: 1 + (pid * 7919 + unix_seconds) mod 200, so that two runs
/// started on one host at different times or by different launchers rarely share a domain.
int FreshDomain();

/// A port of domain_id's participants (the well-known unicast ports of participant ids
/// 0..kPeerParticipantIds-1, discovery and user traffic, and the domain's discovery server
/// port) that some process on this host has bound already, or nothing: the domain is quiet. A
/// participant of another run, a rogue or a forgotten test holds one as long as it lives.
std::optional<int> BusyDomainPort(int domain_id);

/// The first domain from `first` on (wrapping within FreshDomain's range) for which busy_port
/// finds nothing; throws std::runtime_error when every one is busy.
int QuietDomain(int first, const std::function<std::optional<int>(int)>& busy_port);

/// The file an outside program reads to fly drones the scenario leaves to it (team.external),
/// written to run_dir/external.json: the domain, the network settings and QoS a participant
/// must use (idl/CONTRACT.md), Q and the limits, the map (run_dir/map.pcd, written too), the
/// whole team's ids and roles, and per external drone its id, role, participant id,
/// partition, start position and, with security, its PKI member and folder.
void WriteExternalFile(const Scenario& scenario, const StartConfig& start,
                       const perception::World& world, int domain_id,
                       const std::filesystem::path& run_dir, const std::filesystem::path& pki);

}  // namespace sprr::agents
