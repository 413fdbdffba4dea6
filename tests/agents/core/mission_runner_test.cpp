// A drone's mission life cycle on a ManualClock over a scripted exchange (no processes, no
// DDS): it says it is ready until the start, flies on the mission clock's grid, ends with the
// mission, joins late, resumes after a freeze, and gives up on a silent referee.

#include "sprr/agents/core/mission_runner.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <new>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/mission_config.h"
#include "support/threads.h"

namespace sprr::agents {
namespace {

constexpr std::int64_t kT0_ns = 1'700'000'000 * kNsPerS;

// The referee's side, scripted: the test sets the mission status the drone reads.
class ScriptedExchange : public Exchange {
 public:
  void Publish(const StateMsg& m) override {
    states.push_back(m);
    if (state_sent) state_sent(m, m.stamp_ns + send_delay_ns);
  }
  void Publish(const RegionMsg& /*m*/) override { ++regions; }
  void Publish(const TrajectoryMsg& /*m*/) override {}
  void PeerStates(std::vector<StateMsg>* out) override { out->clear(); }
  std::optional<MissionMsg> Mission() override { return mission; }
  std::optional<MissionMsg> MissionReceived(std::int64_t* received_ns) override {
    if (mission && mission_received_ns) *received_ns = *mission_received_ns;
    return mission;
  }
  RejectCounters Rejected() override { return {}; }
  // A send thread that takes any priority, and the priorities it was given in turn.
  bool SetSendPriority(int priority, std::string* /*error*/) override {
    send_priorities.push_back(priority);
    return true;
  }
  std::uint64_t SupersededSends() override { return superseded; }
  std::uint64_t SupersededStates() override { return superseded_states; }
  // With send_thread, a send thread that sends each state send_delay_ns after its stamp.
  bool OnStateSent(StateSent sent) override {
    if (!send_thread) return false;
    state_sent = std::move(sent);
    return true;
  }

  std::optional<MissionMsg> mission;
  std::optional<std::int64_t> mission_received_ns;  ///< when it came, if the exchange says
  std::vector<StateMsg> states;
  int regions = 0;
  std::vector<int> send_priorities;
  std::uint64_t superseded = 0;
  std::uint64_t superseded_states = 0;
  bool send_thread = false;
  std::int64_t send_delay_ns = 0;
  StateSent state_sent;
};

MissionMsg Status(MissionPhase phase, std::int64_t epoch_ns, std::int64_t stamp_ns) {
  MissionMsg m;
  m.phase = phase;
  m.epoch_ns = epoch_ns;
  m.stamp_ns = stamp_ns;
  return m;
}

// Pursuer 0 of a kinematic mission (10 Hz ticks) over an empty map, started at kT0_ns.
struct Drone {
  MissionConfig mission = [] {
    MissionConfig m = MissionConfig::ForFidelity(dynamics::Fidelity::kKinematic);
    m.num_pursuers = 1;
    m.peer_wait_s = 3.0;
    m.t_limit_s = 60.0;
    return m;
  }();
  PlanningMap map{perception::PointCloud{}, mission.world};
  ScriptedExchange exchange;
  ManualClock clock{kT0_ns};
  Agent agent;
  bool stop = false;
  double tick_phase = 0.0;

  /// background: replans on a planner thread, as sprr_agent makes them.
  explicit Drone(bool background = false)
      : agent(
            [&] {
              AgentConfig c = AgentConfigFor(mission, 0, Eigen::Vector3d(5, 5, 2));
              c.plan_in_background = background;
              return c;
            }(),
            &map, &exchange) {}

  FlightResult Fly(int control_priority = 0, int planner_priority = 0, int cpu_latency_us = -1) {
    RunnerOptions options = RunnerOptionsFor(mission, "drone 0");
    options.out = nullptr;
    options.control_priority = control_priority;
    options.planner_priority = planner_priority;
    options.cpu_latency_us = cpu_latency_us;
    options.tick_phase = tick_phase;
    options.stop = [this] { return stop; };
    return MissionRunner(&agent, &exchange, &clock, options).Run();
  }
};

TEST(MissionRunnerTest, SaysItIsReadyUntilTheStartThenFliesOnTheGridUntilTheEnd) {
  // GIVEN a referee that starts the mission 1 s in (epoch 1 s later), speaks every second and
  // declares capture 3 s into the mission
  Drone d;
  const std::int64_t epoch = kT0_ns + 2 * kNsPerS;
  d.clock.on_advance = [&](std::int64_t now) {
    if (now < kT0_ns + kNsPerS) return;
    const std::int64_t second = now - (now - kT0_ns) % kNsPerS;
    const MissionPhase phase =
        now >= epoch + 3 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning;
    d.exchange.mission = Status(phase, epoch, second);
  };
  // WHEN the drone flies
  const FlightResult r = d.Fly();
  // THEN it ended with the mission
  EXPECT_EQ(r.exit_code, kExitMissionOver);
  EXPECT_EQ(r.report.exit_reason, "mission captured");
  EXPECT_FALSE(r.report.joined_late);
  EXPECT_GT(r.report.replans, 20);
  // AND before the epoch every state said ready, after it every state lies on the 10 Hz grid
  ASSERT_GT(d.exchange.states.size(), 40u);
  int flying = 0, ready = 0;
  for (std::size_t i = 0; i + 1 < d.exchange.states.size(); ++i) {
    const StateMsg& s = d.exchange.states[i];
    if (s.stamp_ns < epoch) {
      EXPECT_EQ(s.health, Health::kReady) << i;
      ++ready;
    } else {
      EXPECT_EQ((s.stamp_ns - epoch) % SecondsToNs(0.1), 0) << i;
      ++flying;
    }
    EXPECT_GT(d.exchange.states[i + 1].seq, s.seq);
  }
  EXPECT_GE(flying, 29);
  // AND while waiting (2 s) it said so ten times a second, not at the flight's state rate: a
  // large team's discovery is not drowned in ready states
  EXPECT_NEAR(ready, 2.0 / kWaitPublishPeriodS, 2.0);
  // AND its last word is goodbye
  EXPECT_EQ(d.exchange.states.back().health, Health::kDone);
}

TEST(MissionRunnerTest, CountsTheControlTicksThatRanLaterThanAPeriod) {
  // GIVEN a mission of 30 s on a clock that loses 2.5 control periods once, 1 s in (a replan
  // that held the loop), and is otherwise punctual
  Drone d;
  const double dt_s = 1.0 / d.mission.control_rate_hz;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  bool stalled = false;
  d.clock.on_advance = [&](std::int64_t now) {
    d.exchange.mission = Status(
        now >= epoch + 30 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning, epoch, now);
    if (!stalled && now >= epoch + kNsPerS) {
      stalled = true;
      d.clock.AdvanceS(2.5 * dt_s);
    }
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  ASSERT_EQ(r.report.exit_reason, "mission captured");
  // THEN two ticks missed their deadline (2.5 and 1.5 periods late), the third (0.5) did not
  const DeadlineReport& control = r.report.deadlines.control;
  EXPECT_EQ(control.missed, 2u);
  EXPECT_NEAR(control.max_late_ms, 2.5e3 * dt_s, 1e-6);
  EXPECT_NEAR(static_cast<double>(control.runs), 30.0 / dt_s, 2.0);
  EXPECT_LT(control.p99_late_ms, 1e3 * dt_s);  // 3 late ticks of 300
  // AND it says when: the two missed ticks were due 1 s into the mission, one tick apart
  ASSERT_EQ(control.missed_at_s.size(), 2u);
  EXPECT_NEAR(control.missed_at_s[0], 1.0, 2 * dt_s);
  EXPECT_NEAR(control.missed_at_s[1] - control.missed_at_s[0], dt_s, 1e-9);
  // AND every loop ran, the replans at their rate
  EXPECT_EQ(r.report.deadlines.replan.runs, static_cast<std::uint64_t>(r.report.replans));
  EXPECT_GT(r.report.deadlines.state.runs, 0u);
  EXPECT_LE(r.report.deadlines.state.missed, control.missed);
}

TEST(MissionRunnerTest, TimesItsStatesByWhenTheExchangesSendThreadSentThem) {
  // GIVEN a punctual clock and an exchange whose send thread sends every state 1.8 state
  // periods after its stamp, and lets five states of the flight give way to newer ones; the
  // drone's ticks on the mission's grid or half a tick after it
  for (const double phase : {0.0, 0.5}) {
    Drone d;
    d.tick_phase = phase;
    const double state_period_s = 1.0 / d.mission.state_rate_hz;
    const double dt_s = 1.0 / d.mission.control_rate_hz;
    d.exchange.send_thread = true;
    d.exchange.send_delay_ns = SecondsToNs(1.8 * state_period_s);
    const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
    d.clock.on_advance = [&](std::int64_t now) {
      d.exchange.mission =
          Status(now >= epoch + 3 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning,
                 epoch, now);
      if (now >= epoch + kNsPerS) d.exchange.superseded_states = 5;
    };
    d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
    const FlightResult r = d.Fly();
    ASSERT_EQ(r.report.exit_reason, "mission captured");
    // THEN every state of the flight missed its deadline, by the send thread's delay less the
    // phase its tick came after the stamp, though every tick was on time: the states are
    // timed by when they went out, and the five that never went out missed too
    const DeadlineReport& state = r.report.deadlines.state;
    EXPECT_NEAR(static_cast<double>(state.runs), 3.0 / state_period_s + 5, 2.0) << phase;
    EXPECT_EQ(state.missed, state.runs) << phase;
    EXPECT_NEAR(state.max_late_ms, 1e3 * (1.8 * state_period_s - phase * dt_s), 1e-3) << phase;
    EXPECT_EQ(r.report.deadlines.control.missed, 0u) << phase;
    // AND the ready states of the wait were not among them, nor the goodbye: the send thread
    // stopped calling once the flight was over
    ASSERT_FALSE(state.missed_at_s.empty());
    EXPECT_GE(state.missed_at_s.front(), 0.0) << phase;
    EXPECT_FALSE(d.exchange.state_sent) << phase;
  }
}

TEST(MissionRunnerTest, JoinsAMissionAlreadyRunning) {
  // GIVEN a mission that began 5 s before the drone came up
  Drone d;
  const std::int64_t epoch = kT0_ns - 5 * kNsPerS;
  d.clock.on_advance = [&](std::int64_t now) {
    const MissionPhase phase =
        now >= kT0_ns + 2 * kNsPerS ? MissionPhase::kTimeout : MissionPhase::kRunning;
    d.exchange.mission = Status(phase, epoch, now);
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  // THEN it says it joined late and flies from the mission's current tick, not from zero
  EXPECT_TRUE(r.report.joined_late);
  EXPECT_EQ(r.report.exit_reason, "mission timeout");
  ASSERT_FALSE(d.exchange.states.empty());
  EXPECT_GE(d.exchange.states.front().stamp_ns, kT0_ns);
}

TEST(MissionRunnerTest, ResumesHoveringWhereItWasAfterAFreeze) {
  // GIVEN a running mission in which the drone's process is frozen for 2 s at 1 s
  Drone d;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  bool frozen = false;
  d.clock.on_advance = [&](std::int64_t now) {
    const MissionPhase phase =
        now >= epoch + 5 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning;
    d.exchange.mission = Status(phase, epoch, now);
    if (!frozen && now >= epoch + kNsPerS) {
      frozen = true;
      d.clock.AdvanceS(2.0);
    }
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  // THEN it says it resumed about 2 s behind and does not replay the missed ticks
  ASSERT_FALSE(r.report.peer_events.empty());
  const PeerEventRecord& e = r.report.peer_events.front();
  EXPECT_EQ(e.kind, "resumed");
  EXPECT_NEAR(e.age_s, 2.0, 0.11);
  for (std::size_t i = 1; i < d.exchange.states.size(); ++i)
    EXPECT_LT(d.exchange.states[i].stamp_ns - d.exchange.states[i - 1].stamp_ns, SecondsToNs(2.5));
  EXPECT_EQ(r.report.exit_reason, "mission captured");
}

TEST(MissionRunnerTest, WaitsOutAPartitionAndGivesUpOnlyAfterTheRejoinGrace) {
  // GIVEN a referee that falls silent from 1 s to 9 s into the mission (a partition shorter than
  // the rejoin grace) and declares capture at 12 s
  Drone d;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  d.clock.on_advance = [&](std::int64_t now) {
    const double t = NsToSeconds(now - epoch);
    if (t > 1.0 && t < 9.0) return;
    d.exchange.mission =
        Status(t >= 12.0 ? MissionPhase::kCaptured : MissionPhase::kRunning, epoch, now);
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  // THEN it flew through the silence and heard the verdict
  EXPECT_EQ(r.exit_code, kExitMissionOver);
  EXPECT_EQ(r.report.exit_reason, "mission captured");
}

TEST(MissionRunnerTest, GivesUpOnASilentRefereeAndOnAStartThatNeverComes) {
  // GIVEN a referee that starts the mission and then never speaks again
  Drone d;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  EXPECT_EQ(r.exit_code, kExitNoReferee);
  EXPECT_EQ(r.report.exit_reason, "lost the referee");
  EXPECT_NEAR(NsToSeconds(d.clock.NowNs() - kT0_ns), kRefereeSilenceS + d.mission.peer_rejoin_s,
              0.2);
  // AND with no referee at all it waits a bounded time, then exits saying so
  Drone lonely;
  const FlightResult n = lonely.Fly();
  EXPECT_EQ(n.exit_code, kExitNoReferee);
  EXPECT_EQ(n.report.exit_reason, "no mission start from the referee");
  EXPECT_FALSE(n.report.cpu_percent_by_thread.has_value());  // it never flew: no split
  EXPECT_NEAR(NsToSeconds(lonely.clock.NowNs() - kT0_ns),
              lonely.mission.peer_wait_s + kRefereeSilenceS + 2 * kStartLeadS, 0.1);
}

TEST(MissionRunnerTest, RefusesToFlyWhenItsClockIsOffTheReferees) {
  // GIVEN a referee whose statuses arrive stamped `lag` behind the drone's clock (its clock is
  // behind: the drone's runs ahead), every status fresh
  for (const double lag_s : {0.1, -0.1, 0.02}) {
    Drone d;
    const std::int64_t lag_ns = SecondsToNs(lag_s);
    const std::int64_t epoch = kT0_ns + 2 * kNsPerS;
    d.clock.on_advance = [&](std::int64_t now) {
      const MissionPhase phase =
          now >= epoch + 2 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning;
      d.exchange.mission = Status(phase, epoch, now - lag_ns);
    };
    d.exchange.mission = Status(MissionPhase::kWaiting, 0, kT0_ns - lag_ns);
    const FlightResult r = d.Fly();
    if (std::abs(lag_s) > 0.05) {
      // THEN beyond the 50 ms its peers tolerate it refuses with one line that says by how much
      EXPECT_EQ(r.exit_code, kExitClockOffset) << lag_s;
      EXPECT_NE(r.report.exit_reason.find(lag_s > 0 ? "+0.100 s" : "-0.100 s"), std::string::npos)
          << r.report.exit_reason;
      EXPECT_EQ(r.report.replans, 0);
    } else {
      // AND within it, it flies
      EXPECT_EQ(r.exit_code, kExitMissionOver) << lag_s;
      EXPECT_EQ(r.report.exit_reason, "mission captured");
    }
  }
}

TEST(MissionRunnerTest, JudgesItsClockByWhenTheStatusesArrivedNotWhenItLooked) {
  // GIVEN a synchronised clock and statuses that arrive 5 ms after their stamp, but that the
  // drone only looks at 80 ms after it (more than the 50 ms tolerance: a loaded host, a wait
  // period of 0.1 s)
  Drone d;
  const std::int64_t epoch = kT0_ns + 2 * kNsPerS;
  d.clock.on_advance = [&](std::int64_t now) {
    const MissionPhase phase =
        now >= epoch + 2 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning;
    const std::int64_t stamp = now - SecondsToNs(0.08);
    d.exchange.mission = Status(phase, epoch, stamp);
    d.exchange.mission_received_ns = stamp + SecondsToNs(0.005);
  };
  d.exchange.mission = Status(MissionPhase::kWaiting, 0, kT0_ns - SecondsToNs(0.08));
  d.exchange.mission_received_ns = kT0_ns - SecondsToNs(0.075);
  const FlightResult r = d.Fly();
  // THEN it flies: its clock is 5 ms off at most, whatever the delay of its own looking
  EXPECT_EQ(r.exit_code, kExitMissionOver) << r.report.exit_reason;
  EXPECT_EQ(r.report.exit_reason, "mission captured");
}

TEST(MissionRunnerTest, StatusesALossyLinkDeliversLateDoNotMakeItRefuse) {
  // GIVEN a synchronised clock, but the first statuses (the start among them) arrive 0.3 s late,
  // as a repaired sample does on a lossy link; then one a second arrives on time
  Drone d;
  const std::int64_t epoch = kT0_ns + 3 * kNsPerS;
  std::int64_t last_ns = kT0_ns;
  d.clock.on_advance = [&](std::int64_t now) {
    if (now - last_ns < kNsPerS) return;
    last_ns = now;
    const std::int64_t late_ns = now < kT0_ns + 2 * kNsPerS ? SecondsToNs(0.3) : 0;
    const MissionPhase phase =
        now >= epoch + 3 * kNsPerS ? MissionPhase::kCaptured : MissionPhase::kRunning;
    d.exchange.mission = Status(phase, epoch, now - late_ns);
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns - SecondsToNs(0.3));
  const FlightResult r = d.Fly();
  // THEN it waits for a status that came on time and flies
  EXPECT_EQ(r.exit_code, kExitMissionOver) << r.report.exit_reason;
  EXPECT_EQ(r.report.exit_reason, "mission captured");
}

TEST(MissionRunnerTest, AStopRequestEndsTheFlight) {
  Drone d;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  d.clock.on_advance = [&](std::int64_t now) {
    d.exchange.mission = Status(MissionPhase::kRunning, epoch, now);
    if (now >= epoch + kNsPerS) d.stop = true;
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  EXPECT_EQ(r.exit_code, kExitMissionOver);
  EXPECT_EQ(r.report.exit_reason, "interrupted");
  EXPECT_EQ(d.exchange.states.back().health, Health::kDone);
}

// A tenth of a second of flight on its own thread (so that the test runner keeps its
// scheduling), asking for control_priority; *policy is the flight thread's scheduling policy
// once the mission time has started.
// The scheduling policy of this process's planner thread (Agent names it sprr_planner), or -1
// when there is none.
int PlannerThreadPolicy() { return test::ThreadPolicy(kPlannerThreadName); }

// With a planner thread (planner_priority >= 0), *planner_policy is its policy in flight;
// *policy_after, if given, the flight thread's once the runner has returned.
FlightResult FlyATenthOfASecond(int control_priority, int* policy, int planner_priority = -1,
                                int* planner_policy = nullptr, int* policy_after = nullptr) {
  Drone d(planner_priority >= 0);
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  d.clock.on_advance = [&](std::int64_t now) {
    d.exchange.mission = Status(MissionPhase::kRunning, epoch, now);
    if (now >= epoch) *policy = sched_getscheduler(0);
    if (now >= epoch && planner_policy != nullptr) *planner_policy = PlannerThreadPolicy();
    if (now >= epoch + kNsPerS / 10) d.stop = true;
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  FlightResult r;
  std::thread flight([&] {
    r = d.Fly(control_priority, std::max(planner_priority, 0));
    if (policy_after != nullptr) *policy_after = sched_getscheduler(0);
  });
  flight.join();
  return r;
}

// Whether this process may use SCHED_FIFO (*error says why not).
bool MayUseRealtime(std::string* error) {
  std::thread probe([&] {
    if (SetRealtimePriority(1, error)) SetRealtimePriority(0, error);
  });
  probe.join();
  return error->empty();
}

// The flight's loop runs under SCHED_FIFO when asked, and the report says at which priority;
// where the process may not, the report says 0 and the drone flies on.
TEST(MissionRunnerTest, FliesItsControlLoopAtTheRealTimePriorityAskedFor) {
  int policy = -1;
  int policy_after = -1;
  const FlightResult r = FlyATenthOfASecond(3, &policy, -1, nullptr, &policy_after);
  std::string error;
  if (!MayUseRealtime(&error)) {
    EXPECT_EQ(r.report.control_priority, 0);
    EXPECT_NE(policy, SCHED_FIFO);
    GTEST_SKIP() << "this process may not use SCHED_FIFO (" << error << ")";
  }
  EXPECT_EQ(r.report.control_priority, 3);
  EXPECT_EQ(policy, SCHED_FIFO);
  EXPECT_EQ(r.report.exit_reason, "interrupted");
  // AND once the flight is over the rest (reports, goodbye, teardown) is normally scheduled:
  // real time, it held back the last ticks of the drones still flying
  EXPECT_EQ(policy_after, SCHED_OTHER);
}

// A real-time control loop's planner thread runs under SCHED_FIFO too when asked, below it;
// under a normally scheduled control loop, or at or above its priority, it never does.
TEST(MissionRunnerTest, RunsItsPlannerThreadRealTimeBelowTheControlLoopOnly) {
  std::string error;
  if (!MayUseRealtime(&error))
    GTEST_SKIP() << "this process may not use SCHED_FIFO (" << error << ")";
  int policy = -1;
  int planner_policy = -2;
  FlightResult r = FlyATenthOfASecond(3, &policy, 2, &planner_policy);
  EXPECT_EQ(r.report.control_priority, 3);
  EXPECT_EQ(r.report.planner_priority, 2);
  EXPECT_EQ(planner_policy, SCHED_FIFO);
  for (const auto& [control, planner] : {std::pair{0, 2}, std::pair{3, 3}, std::pair{3, 0}}) {
    planner_policy = -2;
    r = FlyATenthOfASecond(control, &policy, planner, &planner_policy);
    EXPECT_EQ(r.report.planner_priority, 0) << control << " " << planner;
    EXPECT_EQ(planner_policy, SCHED_OTHER) << control << " " << planner;
  }
}

// What a tick publishes leaves from the exchange's send thread one below a real-time control
// loop, and normally scheduled again once the flight is over; under a normally scheduled loop
// (or one at priority 1, with nothing below it) the thread is left alone. The samples the
// exchange never sent are in the report.
TEST(MissionRunnerTest, RunsTheExchangesSendThreadOneBelowARealTimeControlLoop) {
  std::string error;
  if (!MayUseRealtime(&error))
    GTEST_SKIP() << "this process may not use SCHED_FIFO (" << error << ")";
  Drone d;
  d.exchange.superseded = 7;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  std::vector<int> in_flight;
  d.clock.on_advance = [&](std::int64_t now) {
    d.exchange.mission = Status(MissionPhase::kRunning, epoch, now);
    if (now >= epoch && in_flight.empty()) in_flight = d.exchange.send_priorities;
    if (now >= epoch + kNsPerS / 10) d.stop = true;
  };
  FlightResult r;
  std::thread flight([&] { r = d.Fly(3); });
  flight.join();
  EXPECT_EQ(in_flight, std::vector<int>({2}));
  EXPECT_EQ(d.exchange.send_priorities, std::vector<int>({2, 0}));
  EXPECT_EQ(r.report.send_priority, 2);
  EXPECT_EQ(r.report.superseded_sends, 7u);
  for (const int control : {0, 1}) {
    Drone normal;
    normal.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
    normal.clock.on_advance = [&](std::int64_t now) {
      normal.exchange.mission = Status(MissionPhase::kRunning, epoch, now);
      if (now >= epoch + kNsPerS / 10) normal.stop = true;
    };
    std::thread other([&] { r = normal.Fly(control); });
    other.join();
    EXPECT_TRUE(normal.exchange.send_priorities.empty()) << control;
    EXPECT_EQ(r.report.send_priority, 0) << control;
  }
}

// What a drone's report splits its CPU by: every thread of the process, the CPU it ran, its name.
TEST(ThreadCpuTest, ListsEveryThreadWithTheCpuItRanAndItsName) {
  // GIVEN a named thread that has run 30 ms of CPU and waits
  std::atomic<int> spinner_tid{0};
  std::atomic<bool> done{false};
  std::thread spinner([&] {
    pthread_setname_np(pthread_self(), "sprr_test_spin");
    timespec ts{};
    do {
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    } while (ts.tv_sec == 0 && ts.tv_nsec < 30'000'000);
    spinner_tid = CurrentThreadId();
    while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  while (spinner_tid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  // THEN the list has it, with at least those 30 ms, and the calling thread
  const std::vector<ThreadCpu> threads = ThreadCpuTimes();
  const auto find = [&](int tid) {
    return std::find_if(threads.begin(), threads.end(),
                        [&](const ThreadCpu& t) { return t.tid == tid; });
  };
  ASSERT_NE(find(spinner_tid), threads.end());
  EXPECT_GE(find(spinner_tid)->cpu_s, 0.03);
  EXPECT_LT(find(spinner_tid)->cpu_s, 30.0);
  EXPECT_NE(find(CurrentThreadId()), threads.end());
  EXPECT_EQ(ThreadName(spinner_tid), "sprr_test_spin");
  // AND once it has ended it is in neither
  done = true;
  spinner.join();
  const std::vector<ThreadCpu> after = ThreadCpuTimes();
  EXPECT_TRUE(std::none_of(after.begin(), after.end(),
                           [&](const ThreadCpu& t) { return t.tid == spinner_tid; }));
  EXPECT_EQ(ThreadName(spinner_tid), "");
}

TEST(SplitCpuByThreadTest, EachThreadCountsWhatItRanInBetweenUnderItsPart) {
  // GIVEN the control loop (tid 10), a planner, a send thread, a log writer, two middleware
  // threads of which one starts in between, and one thread that ends in between
  const std::vector<ThreadCpu> before = {{10, 1.0, ""}, {11, 2.0, ""}, {12, 0.5, ""},
                                         {13, 0.0, ""}, {14, 4.0, ""}, {15, 9.0, ""}};
  const std::vector<ThreadCpu> after = {
      {10, 1.5, "sprr_agent"},      {11, 2.25, kPlannerThreadName}, {12, 0.625, kSendThreadName},
      {13, 0.0625, kLogThreadName}, {14, 4.5, "sprr_agent"},        {16, 0.125, "sprr_agent"}};
  // THEN each part is what its threads ran since: the new thread from zero, the ended one not
  const CpuByThread split = SplitCpuByThread(before, after, 10);
  EXPECT_DOUBLE_EQ(split.control, 0.5);
  EXPECT_DOUBLE_EQ(split.planner, 0.25);
  EXPECT_DOUBLE_EQ(split.send, 0.125);
  EXPECT_DOUBLE_EQ(split.logs, 0.0625);
  EXPECT_DOUBLE_EQ(split.middleware, 0.625);
  EXPECT_DOUBLE_EQ(split.vehicle_model, 0.0);
  // AND the control loop's thread is told by its id, whatever its name
  EXPECT_DOUBLE_EQ(SplitCpuByThread(before, after, 14).control, 0.5);
}

// The report says where the process's CPU went while it flew: the control loop, of it the
// vehicle model, the rest; together no more than the process's CPU. (The launch tests see
// every part of real drones run.)
TEST(MissionRunnerTest, SplitsItsFlightsCpuByThread) {
  Drone d(true);
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  d.clock.on_advance = [&](std::int64_t now) {
    d.exchange.mission = Status(MissionPhase::kRunning, epoch, now);
    if (now >= epoch + 2 * kNsPerS) d.stop = true;
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly();
  ASSERT_EQ(r.report.exit_reason, "interrupted");
  ASSERT_TRUE(r.report.cpu_percent_by_thread.has_value());
  const CpuByThread& c = *r.report.cpu_percent_by_thread;
  EXPECT_GT(c.control, 0.0);
  EXPECT_GT(c.vehicle_model, 0.0);
  EXPECT_GE(c.planner, 0.0);  // on a manual clock the flight may end before a replan runs
  EXPECT_EQ(c.send, 0.0);     // the scripted exchange has no send thread
  const double parts = c.control + c.planner + c.send + c.logs + c.middleware;
  // the process's CPU was read a moment before the threads'
  EXPECT_LE(parts, r.report.cpu_percent + 100.0 * 1e-3 / r.report.flight_s);
  EXPECT_GT(parts, 0.5 * r.report.cpu_percent);
}

// sprr_agent --cpu: the process's threads (the ones started after it too) on one CPU.
TEST(PinToCpuTest, PinsTheThreadAndWhatItStartsOrSaysWhyNot) {
  const std::vector<int> cpus = AllowedCpus();
  ASSERT_FALSE(cpus.empty());
  int before = -1, pinned = -1, child = -1;
  bool ok = false;
  std::string error;
  std::thread probe([&] {
    before = static_cast<int>(AllowedCpus().size());
    ok = PinToCpu(cpus.back(), &error);
    pinned = sched_getcpu();
    std::thread inner([&] { child = static_cast<int>(AllowedCpus().size()); });
    inner.join();
  });
  probe.join();
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(before, static_cast<int>(cpus.size()));
  EXPECT_EQ(pinned, cpus.back());
  EXPECT_EQ(child, 1);  // inherited
  // AND a CPU this process may not use is refused, naming it and the ones it may
  std::thread refused([&] { ok = PinToCpu(cpus.back() + 1000, &error); });
  refused.join();
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("CPU " + std::to_string(cpus.back() + 1000)), std::string::npos) << error;
  EXPECT_NE(error.find(std::to_string(cpus.front())), std::string::npos) << error;
}

long MinorFaultsOfThisThread() {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return usage.ru_minflt;
}

// Runs body on a thread whose stack is fresh memory of this test's (never touched, so not one
// of the stacks the C library keeps for reuse).
void OnAFreshStack(const std::function<void()>& body) {
  constexpr std::size_t kStackBytes = 2 * 1024 * 1024;
  void* stack =
      mmap(nullptr, kStackBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(stack, MAP_FAILED);
  madvise(stack, kStackBytes, MADV_NOHUGEPAGE);  // page by page, whatever the host's THP
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstack(&attr, stack, kStackBytes);
  pthread_t thread;
  const auto run = [](void* f) -> void* {
    (*static_cast<const std::function<void()>*>(f))();
    return nullptr;
  };
  ASSERT_EQ(pthread_create(&thread, &attr, run, const_cast<std::function<void()>*>(&body)), 0);
  pthread_join(thread, nullptr);
  pthread_attr_destroy(&attr);
  munmap(stack, kStackBytes);
}

// Goes kPrefaultStackBytes - 16 KiB down the stack, one write a page; the minor faults it took.
[[gnu::noinline]] long FaultsGoingDownTheStack() {
  volatile unsigned char frame[kPrefaultStackBytes - 16 * 1024];
  const long before = MinorFaultsOfThisThread();
  for (std::size_t i = 0; i < sizeof(frame); i += 4096) frame[i] = 1;
  return MinorFaultsOfThisThread() - before;
}

// The bound the kernel applies now, the lowest of every process's request (microseconds; a
// very large number when nobody asks), or -1 if `device` cannot be read.
long CurrentCpuLatencyUs(const char* device = kCpuLatencyDevice) {
  const int fd = open(device, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return -1;
  std::int32_t value = -1;
  const bool ok = read(fd, &value, sizeof(value)) == static_cast<ssize_t>(sizeof(value));
  close(fd);
  return ok ? static_cast<long>(value) : -1;
}

// The request is the 32-bit value on the device, held while the object lives: what the
// kernel's CPU latency QoS reads. A regular file stands in for the device here.
TEST(CpuLatencyRequestTest, WritesTheBoundAsA32BitValueAndSaysWhichDeviceFailed) {
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("sprr_cpu_latency_" + std::to_string(getpid()));
  std::ofstream(file).close();
  {
    CpuLatencyRequest request;
    std::string error;
    ASSERT_TRUE(request.Hold(25, &error, file.c_str())) << error;
    EXPECT_TRUE(request.held());
    EXPECT_EQ(CurrentCpuLatencyUs(file.c_str()), 25);
    EXPECT_EQ(std::filesystem::file_size(file), sizeof(std::int32_t));
    request.Release();
    EXPECT_FALSE(request.held());
  }
  std::filesystem::remove(file);
  // A device that is not there, or a negative bound, is refused by name; nothing is held
  CpuLatencyRequest request;
  std::string error;
  EXPECT_FALSE(request.Hold(0, &error, file.c_str()));
  EXPECT_NE(error.find(file.string()), std::string::npos) << error;
  EXPECT_FALSE(request.held());
  EXPECT_FALSE(request.Hold(-1, &error));
  EXPECT_NE(error.find("-1 us"), std::string::npos) << error;
  EXPECT_EQ(CurrentCpuLatencyUs(file.c_str()), -1);
}

// Whether this process may ask the kernel's CPU latency QoS (*error says why not).
bool MayBoundCpuLatency(std::string* error) {
  CpuLatencyRequest probe;
  return probe.Hold(0, error);
}

// Flying with a bound holds it on the kernel's device while the loop runs, says so in the
// report, and lets go when the flight is over; where the process may not, the drone flies on.
TEST(MissionRunnerTest, HoldsTheCpuLatencyBoundWhileItFliesOnly) {
  const long before = CurrentCpuLatencyUs();
  Drone d;
  const std::int64_t epoch = kT0_ns + SecondsToNs(kStartLeadS);
  long in_flight = -2;
  d.clock.on_advance = [&](std::int64_t now) {
    d.exchange.mission = Status(MissionPhase::kRunning, epoch, now);
    if (now >= epoch && in_flight == -2) in_flight = CurrentCpuLatencyUs();
    if (now >= epoch + kNsPerS / 10) d.stop = true;
  };
  d.exchange.mission = Status(MissionPhase::kRunning, epoch, kT0_ns);
  const FlightResult r = d.Fly(0, 0, 0);
  EXPECT_EQ(r.report.exit_reason, "interrupted");
  std::string error;
  if (!MayBoundCpuLatency(&error)) {
    EXPECT_EQ(r.report.cpu_latency_us, -1);
    GTEST_SKIP() << "this process may not bound the CPU latency (" << error << ")";
  }
  EXPECT_EQ(r.report.cpu_latency_us, 0);
  EXPECT_EQ(in_flight, 0);
  // AND once it is over the kernel's bound is what it was (unless another process holds 0)
  if (before != 0) {
    EXPECT_EQ(CurrentCpuLatencyUs(), before);
  }
}

// A real-time loop's first ticks go down a stack and through code they never ran before: every
// new page a fault, tens of microseconds each on a virtual machine, enough at the start of 32
// drones on two cores for a tick to miss its deadline.
TEST(PrefaultForRealtimeTest, MapsTheStackAndTheCodeBeforeTheLoopRuns) {
  // GIVEN a thread that has not prefaulted: going 240 KiB down its stack faults page by page
  long cold = -1, warm = -1;
  std::size_t populated = 0;
  OnAFreshStack([&] { cold = FaultsGoingDownTheStack(); });
  EXPECT_GE(cold, 50);
  // WHEN a thread prefaults first, THEN the same descent takes no fault (allow a couple)
  OnAFreshStack([&] {
    populated = PrefaultForRealtime();
    warm = FaultsGoingDownTheStack();
  });
  EXPECT_LE(warm, 2) << "without it " << cold;
  // AND the read-only file mappings (this test's own code among them) were populated
  EXPECT_GT(populated, 1024u * 1024u);
}

// Memory straight from the kernel, never touched: what a large reserve gets from malloc on a
// fresh heap (a test's malloc may hand back pages an earlier test already touched).
template <typename T>
struct FreshPages {
  using value_type = T;
  FreshPages() = default;
  template <typename U>
  explicit FreshPages(const FreshPages<U>& /*other*/) {}
  T* allocate(std::size_t n) {
    void* p =
        mmap(nullptr, n * sizeof(T), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    madvise(p, n * sizeof(T), MADV_NOHUGEPAGE);
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) { munmap(p, n * sizeof(T)); }
  bool operator==(const FreshPages& /*other*/) const { return true; }
  bool operator!=(const FreshPages& /*other*/) const { return false; }
};

TEST(PrefaultForRealtimeTest, AVectorReservedWrittenFillsWithoutFaults) {
  using Floats = std::vector<float, FreshPages<float>>;
  constexpr std::size_t kFloats = 256 * 1024;  // 1 MiB, 256 pages
  const auto faults_filling = [](Floats* v) {
    const long before = MinorFaultsOfThisThread();
    for (std::size_t i = 0; i < kFloats; ++i) v->push_back(1.0f);
    return MinorFaultsOfThisThread() - before;
  };
  Floats reserved;
  reserved.reserve(kFloats);
  Floats written;
  ReserveWritten(&written, kFloats);
  EXPECT_TRUE(written.empty());
  EXPECT_GE(written.capacity(), kFloats);
  const long reserved_faults = faults_filling(&reserved);
  const long written_faults = faults_filling(&written);
  EXPECT_GE(reserved_faults, 100);  // a page every 1,024 floats
  EXPECT_LE(written_faults, 2) << "reserved only: " << reserved_faults;
  EXPECT_EQ(written.capacity(), reserved.capacity());  // no reallocation either
}

TEST(MissionRunnerTest, NormalScheduleWhenNoPriorityIsAsked) {
  int policy = -1;
  const FlightResult r = FlyATenthOfASecond(0, &policy);
  EXPECT_EQ(r.report.control_priority, 0);
  EXPECT_EQ(policy, SCHED_OTHER);
}

}  // namespace
}  // namespace sprr::agents
