#pragma once
// One drone's mission life cycle (DESIGN.md section 7), whatever carries its messages: wait
// (bounded) for the referee's start while saying it is ready, join in flight if it comes late,
// measure its clock against the referee's on the start status (offset = its receive time minus
// the status's stamp, which a network only makes later) and refuse to fly beyond the tolerance,
// run the agent at the control rate against the clock, resume hovering after a freeze longer
// than the lost limit, stop when the mission ends, on a stop request, or when the referee has
// been silent too long, and say goodbye (health kDone) so that the referee stops waiting.
// sprr_agent runs it over DDS on the system clock; its tests run it over a memory exchange on a
// ManualClock.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sprr/agents/core/agent.h"
#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/csv_log.h"
#include "sprr/agents/core/exchange.h"
#include "sprr/agents/core/mission_config.h"
#include "sprr/agents/core/run_files.h"

namespace sprr::agents {

/// Exit codes of a drone's process.
inline constexpr int kExitMissionOver = 0;  ///< the mission ended (or Ctrl-C)
inline constexpr int kExitNoReferee = 3;    ///< no start, or the referee fell silent
/// Refused to fly: its clock differs from the referee's by more than the peers tolerate.
inline constexpr int kExitClockOffset = 4;

/// Without any word from the referee for this long plus peers.rejoin_s (after the start), the
/// drone gives up: a partition may keep the referee away for the rejoin grace, and the drone
/// flies on meanwhile with the peers it hears.
inline constexpr double kRefereeSilenceS = 5.0;

/// A drone's CSV logs in its run folder: drone_<K>.csv at the state rate, drone_<K>_timing.csv
/// one row per replan. Drained (LogFile): the control loop that writes them makes no system
/// call for them.
class DroneLogs {
 public:
  DroneLogs(const std::string& dir, int id);
  void State(const Agent& agent, double t_s);
  void Timing(const ReplanTiming& t);
  void Flush();
  /// Writes of these logs that found their ring full and wrote to the file themselves.
  std::uint64_t waits() const { return state_.waits() + timing_.waits(); }

 private:
  CsvLog state_;
  CsvLog timing_;
};

/// The default RunnerOptions::wait_publish_period_s: ten ready states a second.
inline constexpr double kWaitPublishPeriodS = 0.1;
/// sprr_agent's default SCHED_FIFO priority of its control loop (RunnerOptions): above the
/// normal scheduler, well below the kernel's own threads (50 for interrupt threads).
inline constexpr int kDefaultControlPriority = 20;
/// sprr_agent's default SCHED_FIFO priority of its planner thread when the control loop is
/// real time: the lowest, below every control loop, above every normally scheduled thread.
inline constexpr int kDefaultPlannerPriority = 1;

struct RunnerOptions {
  std::string name = "drone";  ///< prefix of progress lines
  double peer_wait_s = 20.0;   ///< the referee's wait for drones (bounds ours)
  double t_limit_s = 120.0;
  double peer_lost_after_s = 0.5;
  double peer_rejoin_s = 15.0;
  /// How far this drone's clock may be from the referee's: the receivers' future-stamp
  /// tolerance (ValidationLimits::future_tolerance_s). Beyond it the drone's samples would be
  /// dropped by every peer (its clock ahead) or every peer's by it (behind): it would fly unseen
  /// or blind, so it refuses to fly.
  double clock_tolerance_s = 0.05;
  /// > 0: a drone that resumes further behind the mission clock than this (its peers have
  /// dropped it from the network: the participant lease) calls Exchange::Rejoin.
  double rejoin_network_after_s = 0.0;
  /// Before mission time zero the drone says it is ready (and checks for the start) this often:
  /// slower than in flight, so that a large team's authentication and discovery are not
  /// drowned in state samples nobody needs yet; within half the liveliness lease (agent_main).
  double wait_publish_period_s = kWaitPublishPeriodS;
  /// > 0: the flight's loop (this thread: control, state, adopting replans; not the planner
  /// thread, which the Agent started before) runs under SCHED_FIFO at this priority, so that
  /// neither its own planner nor other processes on the host delay a control tick. Where the
  /// process may not (no CAP_SYS_NICE) it says so once and flies on normally scheduled.
  int control_priority = 0;
  /// > 0, with control_priority above it: the planner thread runs under SCHED_FIFO at this
  /// priority too, so that a replan waits for control loops only, not behind the middleware's
  /// threads and other processes (on a shared computer they held the in-flight replan_cycle
  /// p99 at 4-5 ms against 2 ms alone). Ignored (normal) when the control loop is not real time.
  int planner_priority = 0;
  /// >= 0: while the flight's loop runs, the process holds the kernel's CPU latency QoS at
  /// this many microseconds (CpuLatencyRequest; 0: idle cores poll instead of halting), so
  /// that a tick does not start on a core the host has had meanwhile. Where the process may
  /// not (no access to kCpuLatencyDevice) it says so once and flies on. kNoCpuLatency: the
  /// kernel's own idle states.
  int cpu_latency_us = kNoCpuLatency;
  /// Where in its period this drone's control tick falls, as a fraction of the period in
  /// [0, 1): tick k runs at epoch + (k + tick_phase) dt. Drones that share a computer spread
  /// their ticks over the period (sprr_agent: by id) instead of all waking at once, which on a
  /// small computer queues the last ones behind the others. Mission time is unchanged.
  double tick_phase = 0.0;
  std::FILE* out = stdout;  ///< progress lines; null for none
  /// Polled once per tick and while waiting; a true ends the mission for this drone.
  std::function<bool()> stop = StopRequested;
  /// Polled once per tick: while true the drone's planner hangs (Agent::StallPlanner), a
  /// fault injection; the drone says when it starts and ends.
  std::function<bool()> planner_hung = PlannerHangRequested;
};

/// The options of drone `name` in a mission (its waits and limits), the rest default.
RunnerOptions RunnerOptionsFor(const MissionConfig& mission, std::string name);

/// The deadlines of one of a drone's loops. Each run is recorded with how late it was, in s
/// after its due instant: the control tick when it starts; the state when it went out (sent
/// by the exchange's send thread, or where the exchange has none, its tick done); a replan
/// when it is adopted, after its own tick (so its duration, on
/// the planner thread or inline, counts). A run later than the loop's period is missed: the
/// next one was due before it went out; a replan skipped because the last still ran is missed
/// too.
class DeadlineMeter {
 public:
  /// max_runs: the most runs the flight can have; reserved up front, so that recording never
  /// allocates inside the loop it measures (a growing buffer's copy would itself be late).
  DeadlineMeter(double period_s, double max_runs);
  /// A run due at mission time t_s, late_s after it was due.
  void Record(double late_s, double t_s);
  DeadlineReport Report() const;

 private:
  double period_s_;
  std::vector<float> late_ms_;       ///< float: 4 bytes a control tick
  std::vector<double> missed_at_s_;  ///< reserved kMaxMissTimes
  std::uint64_t runs_ = 0;           ///< counted on beyond the reserve (lateness is not kept then)
  std::uint64_t missed_ = 0;
};

/// Where this process's CPU went between two ThreadCpuTimes (the later one named), s, by
/// thread: the one with id control_tid, the threads this stack names (kPlannerThreadName,
/// kSendThreadName, kLogThreadName) and the rest, the middleware's. A thread started in
/// between counts from zero; one that ended in between is not in `after`, so not in the split.
/// vehicle_model is left 0: the thread times cannot tell it.
CpuByThread SplitCpuByThread(const std::vector<ThreadCpu>& before,
                             const std::vector<ThreadCpu>& after, int control_tid);

struct FlightResult {
  int exit_code = kExitMissionOver;
  DroneReport report;
};

class MissionRunner {
 public:
  /// Every pointer must outlive the runner; logs may be null.
  MissionRunner(Agent* agent, Exchange* exchange, Clock* clock, RunnerOptions options,
                DroneLogs* logs = nullptr);
  FlightResult Run();

 private:
  void Say(const char* fmt, ...) const;
  Agent* agent_;
  Exchange* exchange_;
  Clock* clock_;
  RunnerOptions options_;
  DroneLogs* logs_;
};

}  // namespace sprr::agents
