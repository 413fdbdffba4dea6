#pragma once
// The run summary (DESIGN.md section 8): after every process of a run has been reaped, the
// launcher gathers what the referee and the drones wrote into the run folder, together with how
// each process ended and the faults it applied, into run_dir/summary.json.
//
// Files read from run_dir (each optional; a killed drone may leave a file absent or cut off):
//   referee.json            the referee's verdict (phase, capture, safety minima, rejects, ...)
//   drone_<K>.json          drone K's own report (exit reason, CPU, replans, rejects, peer events)
//   drone_<K>_timing.csv    one row per replan: t_s,<stage>_ms,... (a header row first)
// A file that is absent, or a JSON report that does not parse (cut off), is listed under
// "missing_files" and every value it would have given is null in the summary. A timing CSV row is
// used only if it ends with a newline and has as many fields as the header; a file with a row
// that is not (a killed writer cuts its last line) is listed under "truncated_files", and its
// complete rows still count. Cut-off JSON reports are listed there too.
//
// Percentiles are nearest-rank (core/percentile.h). The report files are core/run_files.h's.

#include <cstdint>
#include <string>
#include <vector>

#include "sprr/agents/config/scenario.h"
#include "sprr/agents/core/percentile.h"
#include "sprr/agents/core/run_files.h"

namespace sprr::agents {

/// How one process of a run ended, as the launcher reaped it.
struct ProcessOutcome {
  std::string name;  ///< "referee" or "drone_<K>"
  int drone = -1;    ///< drone id, -1 for the referee
  int pid = -1;
  bool exited = false;  ///< true: it exited (exit_code is valid); false: a signal ended it
  int exit_code = 0;
  int signal = 0;         ///< the terminating signal when !exited
  bool expected = false;  ///< it was ended by a scheduled fault (launch.faults, action kill)
  /// The launcher sent it SIGTERM or SIGKILL because it outlived the shutdown grace (or on a
  /// second Ctrl-C).
  bool forced_by_launcher = false;
  /// A service of the run (the discovery server) that the launcher stopped after every other
  /// process had ended: its end by that signal is clean.
  bool stopped_at_end = false;
};

/// How a process ended, as the summary says it.
enum class Ending : std::uint8_t {
  kClean,        ///< exit 0
  kNoVerdict,    ///< a drone that exited 3: it never heard the start or the end (a reason)
  kRefused,      ///< a drone that exited 4: its clock was off the referee's, it did not fly
  kFailed,       ///< any other non-zero exit (bad input, an error it reported)
  kCrashed,      ///< a signal nobody sent on purpose (SIGSEGV, SIGABRT, ...)
  kHung,         ///< still running after the grace: the launcher had to end it
  kFaultKilled,  ///< the scheduled kill fault
};
Ending EndingOf(const ProcessOutcome& outcome);
const char* ToString(Ending ending);
/// Failed, crashed or hung: what makes sprr_launch exit 3.
bool IsCrash(const ProcessOutcome& outcome);

/// A fault the launcher applied: when (system clock, ns since the Unix epoch), to which drone,
/// and which action ("kill", "stop", "resume", "clock_offset"; for network faults "cut",
/// "partition", "loss" and, when undone, "cut_end", "partition_end", "loss_end").
struct FaultRecord {
  std::int64_t wall_ns = 0;
  /// Process faults: the drone, or a DiscoveryMember for a discovery server; network faults:
  /// kNetworkFault.
  int drone = 0;
  static constexpr int kNetworkFault = -1;
  std::string action;
  /// Network faults: the hosts named and the drones on them (one side of the fault).
  std::vector<std::string> hosts = {};
  std::vector<int> side = {};
  bool undo = false;        ///< the end of a network fault (noticed as peer_regained)
  std::string detail = {};  ///< what was done, as the event log says it
  bool network() const { return drone == kNetworkFault; }
  bool server() const { return IsDiscoveryMember(drone); }
};

/// The headline numbers of a summary, for the launcher's result table. A value that no file
/// provided is NaN (doubles) or the default shown.
struct RunSummaryView {
  std::string phase;   ///< the referee's final phase; empty if referee.json is absent
  std::string reason;  ///< the referee's reason; empty if absent
  bool captured = false;
  double capture_time_s = 0.0;  ///< NaN when not captured
  int captured_by = -1;
  double min_pursuer_separation_m = 0.0;  ///< the referee's; compare with 2 r_s
  double min_obstacle_clearance_m = 0.0;  ///< min over the referee and every drone; vs r_s
  bool separation_ok = false;             ///< min_pursuer_separation_m >= 2 r_s
  bool clearance_ok = false;              ///< min_obstacle_clearance_m >= r_s
  std::uint64_t rejected_messages = 0;    ///< referee + every drone
  int crashed_processes = 0;              ///< failed, crashed or hung (IsCrash)
  std::vector<std::string> crashed_names;
  /// Drones that exited 3 or 4 (Ending::kNoVerdict, kRefused): a reason, not a crash.
  std::vector<std::string> no_verdict_names;
  double replan_p50_ms = 0.0;  ///< replan_cycle over all drones together
  double replan_p99_ms = 0.0;
  double mean_cpu_percent = 0.0;  ///< mean over the drones that reported it
  /// The drones' CPU by thread (DroneReport::cpu_percent_by_thread), mean over the ones that
  /// reported it, and how many did; and their CPU less the vehicle model's share, mean over the
  /// same: what the flight software took, without the simulated hardware.
  CpuByThread mean_cpu_by_thread;
  int cpu_by_thread_drones = 0;
  double mean_cpu_without_vehicle_percent = 0.0;
  /// Missed deadlines summed over the drones (DeadlineMeter), and the worst drone's p99
  /// lateness of its control ticks.
  std::uint64_t missed_control = 0;
  /// Of those, the ticks missed with a quarter of the other drones late too (MissedTogether),
  /// out of the ones whose times the drones recorded (the first kMaxMissTimes of each drone's).
  std::uint64_t missed_control_together = 0;
  std::uint64_t missed_control_timed = 0;
  std::uint64_t missed_state = 0;
  std::uint64_t missed_replan = 0;
  /// Log writes of the control loops that waited for the disk (DroneReport::log_waits), summed.
  std::uint64_t log_waits = 0;
  double control_p99_late_ms = 0.0;
  int realtime_drones = 0;          ///< drones whose control loop ran under SCHED_FIFO
  int realtime_planner_drones = 0;  ///< drones whose planner thread ran under SCHED_FIFO
  int pinned_drones = 0;            ///< drones whose process ran on one CPU (sprr_agent --cpu)
  /// Drones that held the CPU latency QoS while they flew (sprr_agent --cpu-latency-us), and the
  /// lowest bound they held (us; -1 when none did).
  int latency_bound_drones = 0;
  int cpu_latency_us = -1;
  /// The distinct tick phases of the pinned drones (their --tick-phase): as many as the pinned
  /// drones when each ticks on its own phase, fewer when they tick in groups (--tick-group).
  int tick_phases = 0;
  /// By drone id 0..n (NaN for a drone that did not report).
  std::vector<double> cpu_percent_by_drone;
  std::vector<std::string> missing_files;
};

/// Reads the files the referee and the drones left in run_dir and writes run_dir/summary.json
/// (written to a temporary file, then renamed). Absent or cut-off inputs are reported, never
/// thrown on; throws std::runtime_error only if summary.json itself cannot be written.
///
/// summary.json holds: scenario, run_dir, domain_id, phase, reason, captured, capture_time_s,
/// captured_by, min_pursuer_separation_m, min_obstacle_clearance_m, r_capture_m, r_safe_m,
/// world, num_pursuers, t_limit_s, safety {separation_ok, clearance_ok, separation_breaches,
/// clearance_breaches}, rejected_messages, rejected_by_reason, rejected_by_process,
/// crashed_processes [{name, ending, exit_code, signal}], without_verdict [name], processes
/// [{..., ending}], timing_ms {stage: {p50, p99, max,
/// count}}, timing_ms_by_drone, deadlines {control|state|replan: {runs, missed, missed_timed,
/// missed_together, p99_late_ms_max, max_late_ms}}, deadlines_by_drone, log_waits (the drones'
/// log writes that waited for the disk, summed),
/// realtime_control_drones (drones whose control loop ran under SCHED_FIFO),
/// realtime_planner_drones (the same of their planner threads), pinned_drones (whose process
/// ran on one CPU), tick_phases (the distinct tick phases of those), cpu_latency {drones (that
/// held the CPU latency QoS), us (the lowest bound held, null if none)}, cpu_percent {mean, max,
/// by_drone, by_thread {control, vehicle_model, planner, send, logs, middleware: the means},
/// mean_without_vehicle_model}, drones, faults [{wall_ns, drone, action, noticed_by {K: s},
/// not_noticed_because {K: text}, a server's: process, peers_lost_after}], lost_drones,
/// missing_at_start, missing_files, truncated_files.
///
/// noticed_by: for each drone K (other than the faulted one) whose report exists, the seconds
/// from the fault's wall_ns to K's first peer event about the faulted drone at or after it —
/// peer_lost for kill and stop, peer_regained for resume — or null if K never saw one. For a
/// network fault, the event is about any drone across it from K (K on the named hosts: any
/// drone elsewhere; else any drone on them; a fault on every host: any other drone), peer_lost
/// when applied, peer_regained when undone. A fault of the discovery server (drone null,
/// process "discovery" or "discovery2") is noticed by nobody; peers_lost_after {K: [ids]} lists the
/// peers each drone logged lost at or after it, each once (none: the team flew on without its
/// server).
RunSummaryView WriteRunSummary(const std::string& run_dir, const Scenario& scenario, int domain_id,
                               const std::vector<ProcessOutcome>& processes,
                               const std::vector<FaultRecord>& faults);

}  // namespace sprr::agents
