#include "sprr/agents/core/mission_runner.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <mutex>
#include <optional>
#include <unordered_map>

#include "sprr/agents/core/percentile.h"

namespace sprr::agents {
namespace {

/// Ends the exchange's calls into a flight's state meter when the flight's scope ends, however
/// it ends (declared after the meter, so before it goes).
class StateSentScope {
 public:
  explicit StateSentScope(Exchange* exchange) : exchange_(exchange) {}
  ~StateSentScope() { exchange_->OnStateSent({}); }
  StateSentScope(const StateSentScope&) = delete;
  StateSentScope& operator=(const StateSentScope&) = delete;

 private:
  Exchange* exchange_;
};

// Statuses a drone whose clock looks ahead of the referee's waits for before it refuses: the
// smallest delay over five (four of them a status period apart) is a network's, not a lossy
// link's repair.
constexpr int kClockJudgeStatuses = 5;

// How long before mission time zero a drone stops waiting to set up its flight (real-time
// priorities, the meters): 17 drones on two cores took up to 8 ms for it together.
constexpr double kSetupLeadS = 0.05;

const char* RoleName(Role r) { return r == Role::kEvader ? "evader" : "pursuer"; }

}  // namespace

DroneLogs::DroneLogs(const std::string& dir, int id)
    : state_(dir + "/" + DroneStateFile(id),
             "t_s,id,role,x,y,z,vx,vy,vz,ax,ay,az,qw,qx,qy,qz,health,goal_x,goal_y,goal_z,"
             "region_volume_m3,clearance_m",
             1.0, LogFile::Mode::kDrained),
      timing_(dir + "/" + DroneTimingFile(id),
              "t_s,own_region_ms,evader_region_ms,strategy_ms,route_ms,front_end_ms,"
              "back_end_ms,replan_cycle_ms",
              1.0, LogFile::Mode::kDrained) {}

void DroneLogs::State(const Agent& agent, double t_s) {
  const StateMsg& s = agent.state();
  const Eigen::Vector3d& g = agent.decision().goal.point;
  char line[512];
  std::snprintf(line, sizeof(line),
                "%.3f,%d,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%.3f,%.5f,%.5f,%.5f,%.5f,%s,"
                "%.3f,%.3f,%.3f,%.3f,%.4f",
                t_s, s.id, RoleName(s.role), s.p.x(), s.p.y(), s.p.z(), s.v.x(), s.v.y(), s.v.z(),
                s.a.x(), s.a.y(), s.a.z(), s.q.w(), s.q.x(), s.q.y(), s.q.z(), ToString(s.health),
                g.x(), g.y(), g.z(), agent.region_volume_m3(), agent.clearance_m());
  state_.Line(line);
}

void DroneLogs::Timing(const ReplanTiming& t) {
  timing_.Row({t.t_s, t.own_region_ms, t.evader_region_ms, t.strategy_ms, t.route_ms,
               t.front_end_ms, t.back_end_ms, t.replan_cycle_ms});
}

void DroneLogs::Flush() {
  state_.Flush();
  timing_.Flush();
}

CpuByThread SplitCpuByThread(const std::vector<ThreadCpu>& before,
                             const std::vector<ThreadCpu>& after, int control_tid) {
  std::unordered_map<int, double> start_s;
  for (const ThreadCpu& t : before) start_s[t.tid] = t.cpu_s;
  CpuByThread split;
  for (const ThreadCpu& t : after) {
    const auto it = start_s.find(t.tid);
    const double s = std::max(0.0, t.cpu_s - (it == start_s.end() ? 0.0 : it->second));
    double* into = t.tid == control_tid           ? &split.control
                   : t.name == kPlannerThreadName ? &split.planner
                   : t.name == kSendThreadName    ? &split.send
                   : t.name == kLogThreadName     ? &split.logs
                                                  : &split.middleware;
    *into += s;
  }
  return split;
}

RunnerOptions RunnerOptionsFor(const MissionConfig& mission, std::string name) {
  RunnerOptions o;
  o.name = std::move(name);
  o.peer_wait_s = mission.peer_wait_s;
  o.t_limit_s = mission.t_limit_s;
  o.peer_lost_after_s = mission.peer_lost_after_s;
  o.peer_rejoin_s = mission.peer_rejoin_s;
  o.clock_tolerance_s = ValidationLimitsFor(mission, 0).future_tolerance_s;
  return o;
}

MissionRunner::MissionRunner(Agent* agent, Exchange* exchange, Clock* clock, RunnerOptions options,
                             DroneLogs* logs)
    : agent_(agent),
      exchange_(exchange),
      clock_(clock),
      options_(std::move(options)),
      logs_(logs) {}

void MissionRunner::Say(const char* fmt, ...) const {
  if (options_.out == nullptr) return;
  std::fprintf(options_.out, "%s: ", options_.name.c_str());
  va_list args;
  va_start(args, fmt);
  std::vfprintf(options_.out, fmt, args);
  va_end(args);
  std::fputc('\n', options_.out);
  std::fflush(options_.out);
}

DeadlineMeter::DeadlineMeter(double period_s, double max_runs) : period_s_(period_s) {
  ReserveWritten(&late_ms_, static_cast<std::size_t>(std::max(0.0, std::ceil(max_runs))));
  ReserveWritten(&missed_at_s_, kMaxMissTimes);
}

void DeadlineMeter::Record(double late_s, double t_s) {
  ++runs_;
  if (late_ms_.size() < late_ms_.capacity()) late_ms_.push_back(static_cast<float>(1e3 * late_s));
  if (late_s > period_s_) {
    ++missed_;
    if (missed_at_s_.size() < kMaxMissTimes) missed_at_s_.push_back(t_s);
  }
}

DeadlineReport DeadlineMeter::Report() const {
  DeadlineReport r;
  r.runs = runs_;
  r.missed = missed_;
  r.missed_at_s = missed_at_s_;
  if (late_ms_.empty()) return r;
  r.p99_late_ms = Percentile(std::vector<double>(late_ms_.begin(), late_ms_.end()), 99.0);
  r.max_late_ms = *std::max_element(late_ms_.begin(), late_ms_.end());
  return r;
}

FlightResult MissionRunner::Run() {
  Agent& agent = *agent_;
  Clock& clock = *clock_;
  const AgentConfig& config = agent.config();
  FlightResult result;
  DroneReport& report = result.report;
  report.id = config.drone.id;
  report.role = RoleName(config.drone.role);
  const auto stop = [this] { return options_.stop && options_.stop(); };

  const double silence_limit_s = kRefereeSilenceS + options_.peer_rejoin_s;
  const double t_end_s = options_.t_limit_s + 2 * silence_limit_s;
  const std::int64_t lost_ns = SecondsToNs(options_.peer_lost_after_s);
  // The flight ends by t_end_s at the latest (the runner gives up on a silent referee then).
  // The meters' memory is written here, while the drone waits, not as the team starts.
  const double max_ticks = t_end_s / config.control_dt_s + 1.0;
  DeadlineMeter control_deadlines(config.control_dt_s, max_ticks);
  DeadlineMeter state_deadlines(config.state_every_ticks * config.control_dt_s,
                                max_ticks / config.state_every_ticks + 1.0);
  DeadlineMeter replan_deadlines(config.replan_every_ticks * config.control_dt_s,
                                 max_ticks / config.replan_every_ticks + 1.0);
  // A real-time loop's first ticks must not wait for the kernel to map its stack and the code
  // it runs the first time (PrefaultForRealtime): done now, while the drone waits.
  if (options_.control_priority > 0) PrefaultForRealtime();

  // Wait for the referee's start, bounded.
  const std::int64_t wait_start_ns = clock.NowNs();
  const std::int64_t wait_limit_ns =
      SecondsToNs(options_.peer_wait_s + kRefereeSilenceS + 2 * kStartLeadS);
  const std::int64_t wait_period_ns = SecondsToNs(options_.wait_publish_period_s);
  std::optional<MissionMsg> mission;
  // The smallest receive-minus-stamp over the statuses seen: the clock offset plus the least
  // network delay. The first status may be the one the topic kept for late joiners, up to a
  // status period old, so a start is judged on two at least.
  std::optional<std::int64_t> offset_ns;
  std::int64_t last_stamp_ns = 0;
  int statuses = 0;
  while (!stop()) {
    const std::int64_t now = clock.NowNs();
    // When the status arrived, where the exchange knows: else now, up to a wait period later.
    std::int64_t received_ns = now;
    mission = exchange_->MissionReceived(&received_ns);
    if (mission && mission->stamp_ns != last_stamp_ns) {
      last_stamp_ns = mission->stamp_ns;
      ++statuses;
      const std::int64_t delay_ns = received_ns - mission->stamp_ns;
      offset_ns = std::min(offset_ns.value_or(delay_ns), delay_ns);
    }
    if (mission && Ended(mission->phase)) break;
    if (mission && mission->phase != MissionPhase::kWaiting && statuses >= 2) {
      // A status that arrives late (a lossy link repairs it) makes this clock look ahead, so a
      // drone that looks ahead is judged on more statuses; one that looks behind is behind.
      const bool ahead = NsToSeconds(*offset_ns) > options_.clock_tolerance_s;
      if (!ahead || statuses >= kClockJudgeStatuses) break;
    }
    if (now - wait_start_ns > wait_limit_ns) break;
    agent.PublishWaiting(now);
    clock.SleepUntilNs(now + wait_period_ns);
  }

  double flight_s = 0.0, cpu_s = 0.0;
  std::optional<CpuByThread> by_thread_s;  ///< none where /proc could not list the threads
  if (stop()) {
    report.exit_reason = "interrupted before the mission started";
  } else if (!mission || mission->phase == MissionPhase::kWaiting) {
    report.exit_reason = "no mission start from the referee";
    result.exit_code = kExitNoReferee;
  } else if (Ended(mission->phase)) {
    report.exit_reason = std::string("the mission had ended (") + ToString(mission->phase) + ")";
  } else if (std::abs(NsToSeconds(*offset_ns)) > options_.clock_tolerance_s) {
    char text[256];
    std::snprintf(text, sizeof(text),
                  "refused to fly: this drone's clock is %+.3f s off the referee's (tolerance "
                  "%.3f s), so every peer would drop its samples or it theirs; synchronise the "
                  "hosts' clocks (NTP/PTP)",
                  NsToSeconds(*offset_ns), options_.clock_tolerance_s);
    report.exit_reason = text;
    result.exit_code = kExitClockOffset;
    Say("%s", text);
  } else {
    const std::int64_t epoch = mission->epoch_ns;
    const std::int64_t dt_ns = SecondsToNs(config.control_dt_s);
    // Tick k is due at tick0 + k dt: the mission's grid shifted by this drone's phase.
    const std::int64_t tick0 =
        epoch + static_cast<std::int64_t>(std::clamp(options_.tick_phase, 0.0, 1.0) *
                                          static_cast<double>(dt_ns));
    std::int64_t tick = 0;
    const std::int64_t now0 = clock.NowNs();
    if (now0 > tick0) {
      tick = (now0 - tick0 + dt_ns - 1) / dt_ns;
      agent.Reset(tick);
      report.joined_late = true;
      Say("joining the mission in flight at t = %.2f s",
          static_cast<double>(tick) * config.control_dt_s);
    }
    // Until just before mission time zero the drone keeps saying it is ready (the validator
    // bounds how far ahead an epoch may lie; the wait limit bounds it again). It stops
    // kSetupLeadS early: every drone of the team wakes for the start at the same instant, and
    // its set-up below must be done before its first tick, not queued behind the others'.
    const std::int64_t setup_ns = epoch - SecondsToNs(kSetupLeadS);
    while (!stop() && clock.NowNs() < setup_ns && clock.NowNs() - wait_start_ns < wait_limit_ns) {
      agent.PublishWaiting(clock.NowNs());
      clock.SleepUntilNs(std::min(setup_ns, clock.NowNs() + wait_period_ns));
    }
    // A state is due with its tick and out when it has been sent: by the exchange's send thread
    // where it has one (its stamp is the tick's mission time, its tick was the phase later).
    // Set up before the loop goes real time: it takes a lock the send thread holds across
    // its writes.
    std::mutex state_mutex;  // the send thread's records against the report below
    const std::int64_t phase_ns = tick0 - epoch;
    const StateSentScope states_sent(exchange_);
    const std::uint64_t superseded_states0 = exchange_->SupersededStates();
    const bool states_sent_elsewhere =
        exchange_->OnStateSent([&](const StateMsg& m, std::int64_t sent_ns) {
          // Not the ready states of the wait (a late joiner's are stamped after the epoch).
          if (m.health == Health::kReady) return;
          std::lock_guard<std::mutex> lock(state_mutex);
          state_deadlines.Record(NsToSeconds(sent_ns - m.stamp_ns - phase_ns),
                                 NsToSeconds(m.stamp_ns - epoch));
        });
    if (options_.control_priority > 0) {
      std::string error;
      if (SetRealtimePriority(options_.control_priority, &error))
        report.control_priority = options_.control_priority;
      else
        Say("control loop normally scheduled: %s", error.c_str());
    }
    CpuLatencyRequest idle_bound;
    if (options_.cpu_latency_us >= 0) {
      std::string error;
      if (idle_bound.Hold(options_.cpu_latency_us, &error))
        report.cpu_latency_us = options_.cpu_latency_us;
      else
        Say("cores idle as the kernel chooses: %s", error.c_str());
    }
    if (report.control_priority > options_.planner_priority && options_.planner_priority > 0) {
      std::string error;
      if (agent.SetPlannerPriority(options_.planner_priority, &error))
        report.planner_priority = options_.planner_priority;
      else
        Say("planner normally scheduled: %s", error.c_str());
    }
    // What a tick publishes goes out from the exchange's send thread, if it has one: one below
    // the control loop, so that it waits for control loops only, and the core's receive
    // threads wake once for the samples of its ticks instead of once for each.
    if (report.control_priority > 1) {
      std::string error;
      const int send_priority = report.control_priority - 1;
      if (exchange_->SetSendPriority(send_priority, &error))
        report.send_priority = send_priority;
      else if (!error.empty())
        Say("send thread normally scheduled: %s", error.c_str());
    }
    const std::vector<ThreadCpu> threads0 = ThreadCpuTimes();
    const double model0_s = agent.stats().vehicle_model_s;
    const double cpu0 = ProcessCpuSeconds();
    const std::int64_t wall0 = clock.NowNs();
    std::size_t timing_logged = 0;
    while (true) {
      if (stop()) {
        report.exit_reason = "interrupted";
        break;
      }
      clock.SleepUntilNs(tick0 + tick * dt_ns);
      // A process frozen (SIGSTOP) or starved for longer than the lost limit does not replay
      // the ticks it missed: its peers have dropped it meanwhile. It resumes at the current
      // tick, hovering where it was, and says so.
      const std::int64_t due_ns = tick0 + tick * dt_ns;
      const std::int64_t behind_ns = clock.NowNs() - due_ns;
      control_deadlines.Record(NsToSeconds(behind_ns),
                               static_cast<double>(tick) * config.control_dt_s);
      if (behind_ns > lost_ns) {
        const std::int64_t now_tick = (clock.NowNs() - tick0) / dt_ns;
        const double t_now_s = static_cast<double>(now_tick) * config.control_dt_s;
        Say("t = %.2f s: resumed %.2f s behind the mission clock; hovering", t_now_s,
            NsToSeconds(behind_ns));
        report.peer_events.push_back(
            {"resumed", config.drone.id, t_now_s, clock.NowNs(), NsToSeconds(behind_ns)});
        agent.ResetAt(now_tick, agent.position());
        tick = now_tick;
        if (options_.rejoin_network_after_s > 0.0 &&
            NsToSeconds(behind_ns) > options_.rejoin_network_after_s) {
          Say("t = %.2f s: rejoining the network (dropped by the peers meanwhile)", t_now_s);
          // The new participant's threads would inherit this thread's real-time priority.
          std::string error;
          if (report.control_priority > 0) SetRealtimePriority(0, &error);
          exchange_->Rejoin();
          if (report.control_priority > 0) SetRealtimePriority(report.control_priority, &error);
        }
      }
      if (options_.planner_hung) {
        const bool hung = options_.planner_hung();
        if (hung != agent.planner_stalled()) {
          Say("t = %.2f s: planner %s (fault injection)",
              static_cast<double>(tick) * config.control_dt_s, hung ? "hung" : "released");
          agent.StallPlanner(hung);
        }
      }
      const std::size_t replans_before = agent.timing().size();
      agent.Tick(tick, epoch);
      // After a resume the tick is the current one: what is late is this tick's own work.
      const double done_late_s =
          NsToSeconds(clock.NowNs() - std::max(due_ns, tick0 + tick * dt_ns));
      const double t_s = static_cast<double>(tick) * config.control_dt_s;
      if (agent.published_state() && !states_sent_elsewhere)
        state_deadlines.Record(done_late_s, t_s);
      // A replan is due at its own tick, however many ticks later the planner thread
      // handed it back.
      if (agent.timing().size() > replans_before) {
        const double replan_t_s = agent.timing().back().t_s;
        replan_deadlines.Record(NsToSeconds(clock.NowNs() - StampNs(tick0, replan_t_s)),
                                replan_t_s);
      }
      if (agent.published_state()) {
        if (logs_ != nullptr) logs_->State(agent, t_s);
        for (const PeerEvent& e : agent.TakeEvents()) {
          report.peer_events.push_back({ToString(e.kind), e.id, e.t_s, clock.NowNs(), e.age_s});
          if (e.kind != PeerEvent::Kind::kJoined)
            Say("t = %.2f s: %s %d (newest sample %.2f s old)", e.t_s, ToString(e.kind), e.id,
                e.age_s);
        }
        mission = exchange_->Mission();
        if (mission && Ended(mission->phase)) {
          report.exit_reason = std::string("mission ") + ToString(mission->phase);
          break;
        }
        const double silent_s = NsToSeconds(clock.NowNs() - mission->stamp_ns);
        if (silent_s > silence_limit_s || t_s > t_end_s) {
          report.exit_reason = "lost the referee";
          result.exit_code = kExitNoReferee;
          break;
        }
      }
      if (logs_ != nullptr) {
        for (; timing_logged < agent.timing().size(); ++timing_logged)
          logs_->Timing(agent.timing()[timing_logged]);
      }
      ++tick;
    }
    flight_s = NsToSeconds(clock.NowNs() - wall0);
    cpu_s = ProcessCpuSeconds() - cpu0;
    std::vector<ThreadCpu> threads1 = ThreadCpuTimes();
    const double model_s = agent.stats().vehicle_model_s - model0_s;
    // The flight is over, and what is left (the reports, the goodbye, the middleware's
    // teardown: milliseconds) runs normally scheduled: at real-time priority it held back
    // the ticks of the drones still flying the mission's last instant, which end a tick later.
    std::string error;
    if (report.planner_priority > 0) agent.SetPlannerPriority(0, &error);
    if (report.send_priority > 0) exchange_->SetSendPriority(0, &error);
    if (report.control_priority > 0) SetRealtimePriority(0, &error);
    idle_bound.Release();
    if (!threads0.empty() && !threads1.empty()) {
      for (ThreadCpu& t : threads1) t.name = ThreadName(t.tid);
      by_thread_s = SplitCpuByThread(threads0, threads1, CurrentThreadId());
      by_thread_s->vehicle_model = model_s;
    }
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      report.deadlines = {control_deadlines.Report(), state_deadlines.Report(),
                          replan_deadlines.Report()};
    }
    // A state that gave way to a newer one before the send thread got to it never went out:
    // missed as surely.
    const std::uint64_t superseded_states = exchange_->SupersededStates() - superseded_states0;
    report.deadlines.state.runs += superseded_states;
    report.deadlines.state.missed += superseded_states;
    // A replan skipped because the last still ran missed its deadline as surely.
    report.deadlines.replan.missed += static_cast<std::uint64_t>(agent.stats().skipped_replans);
  }

  // Say goodbye so the referee stops waiting for this drone.
  StateMsg last = agent.state();
  last.seq++;
  last.stamp_ns = std::max(last.stamp_ns + 1, std::min(last.stamp_ns + kNsPerS, clock.NowNs()));
  last.health = Health::kDone;
  exchange_->Publish(last);

  const AgentStats& st = agent.stats();
  report.flight_s = flight_s;
  report.cpu_s = cpu_s;
  const double percent_per_s = flight_s > 0.0 ? 100.0 / flight_s : 0.0;
  report.cpu_percent = percent_per_s * cpu_s;
  if (by_thread_s) report.cpu_percent_by_thread = *by_thread_s * percent_per_s;
  report.replans = st.replans;
  report.unusable_regions = st.unusable_regions;
  report.failed_plans = st.failed_plans;
  report.braking_plans = st.braking_plans;
  report.vehicle_faults = st.vehicle_faults;
  report.min_obstacle_clearance_m = st.min_obstacle_clearance_m;
  report.rejected = RejectReport::Of(exchange_->Rejected());
  report.superseded_sends = exchange_->SupersededSends();
  if (logs_ != nullptr) {
    logs_->Flush();
    report.log_waits = logs_->waits();
  }
  return result;
}

}  // namespace sprr::agents
