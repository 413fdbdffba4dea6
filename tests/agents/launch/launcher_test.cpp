// The launcher's schedule against fake processes on a ManualClock (nothing is forked): start
// order and delays, the fault schedule, the shutdown escalation, Ctrl-C, and how each process's
// end is judged.
#include "sprr/agents/launch/launcher.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/run_files.h"
#include "sprr/perception/map_io.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;
constexpr std::int64_t kT0_ns = 1'700'000'000 * kNsPerS;

/// Processes that do what the test says: each ends when it gets a deadly signal or when the
/// test ends it; every spawn and signal is recorded with its time.
class FakeProcesses : public ProcessControl {
 public:
  explicit FakeProcesses(Clock* clock) : clock_(clock) {}
  pid_t Spawn(const std::vector<std::string>& argv, const std::string& /*output*/,
              bool append) override {
    const pid_t pid = next_pid_++;
    names[pid] = argv.front();
    spawned.push_back({NsToSeconds(clock_->NowNs() - kT0_ns), argv, append});
    return pid;
  }
  int Signal(pid_t pid, int sig) override {
    signals.push_back({NsToSeconds(clock_->NowNs() - kT0_ns), pid, sig});
    if (sig == SIGKILL || (sig == SIGTERM && !ignores_term.count(pid)) ||
        (sig == SIGINT && exits_on_int.count(pid)))
      End(pid, sig == SIGINT ? 0 : -sig);
    return 0;
  }
  bool Reap(pid_t* pid, int* status) override {
    if (ended_.empty()) return false;
    *pid = ended_.front().first;
    *status = ended_.front().second;
    ended_.erase(ended_.begin());
    return true;
  }
  /// Ends pid: code >= 0 an exit with that code, < 0 death by signal -code.
  void End(pid_t pid, int code) {
    if (gone_.count(pid)) return;
    gone_.insert({pid, true});
    ended_.push_back({pid, code >= 0 ? W_EXITCODE(code, 0) : W_EXITCODE(0, -code)});
  }
  struct Spawned {
    double t_s;
    std::vector<std::string> argv;
    bool append;
  };
  struct Sent {
    double t_s;
    pid_t pid;
    int sig;
  };
  std::vector<Spawned> spawned;
  std::vector<Sent> signals;
  std::map<pid_t, std::string> names;
  std::map<pid_t, bool> ignores_term, exits_on_int;

 private:
  Clock* clock_;
  pid_t next_pid_ = 100;
  std::vector<std::pair<pid_t, int>> ended_;
  std::map<pid_t, bool> gone_;
};

struct LaunchFixture {
  Scenario scenario = [] {
    Scenario s;
    s.mission.num_pursuers = 2;
    s.launch.start_delay_s = {0.0, 2.0, 0.0};
    s.launch.shutdown_grace_s = 4.0;
    s.launch.faults = {{3.0, 0, FaultEvent::Action::kStop},
                       {1.0, 2, FaultEvent::Action::kKill},
                       {4.0, 0, FaultEvent::Action::kResume}};
    return s;
  }();
  // One folder per test: ctest runs the tests of this file in parallel processes.
  fs::path dir = fs::path(testing::TempDir()) /
                 (std::string("launcher_test_") +
                  testing::UnitTest::GetInstance()->current_test_info()->name());
  ManualClock clock{kT0_ns};
  FakeProcesses processes{&clock};
  int interrupts = 0;
  std::unique_ptr<Launcher> launcher;

  LaunchFixture() {
    fs::remove_all(dir);
    fs::create_directories(dir);
    launcher = std::make_unique<Launcher>(scenario, dir, true, &processes, &clock,
                                          [this] { return interrupts; });
    launcher->Add({"referee", -1, {"referee"}, "", 0.0});
    for (int k = 0; k < scenario.num_drones(); ++k)
      launcher->Add({DroneName(k),
                     k,
                     {DroneName(k)},
                     "",
                     scenario.launch.start_delay_s[static_cast<std::size_t>(k)]});
  }
  /// The newest process of that name (a restarted server has two).
  pid_t Pid(const std::string& name) const {
    pid_t newest = -1;
    for (const auto& [pid, n] : processes.names)
      if (n == name) newest = pid;
    return newest;
  }
  /// launch_events.csv as it stands.
  std::string Events() const {
    std::ifstream events(dir / kLaunchEventsFile);
    return {std::istreambuf_iterator<char>(events), std::istreambuf_iterator<char>()};
  }
  /// Signals to every process of that name, in order.
  std::vector<int> SignalsTo(const std::string& name) const {
    std::vector<int> out;
    for (const auto& s : processes.signals)
      if (processes.names.at(s.pid) == name) out.push_back(s.sig);
    return out;
  }
};

TEST(LauncherTest, StartsInOrderAppliesTheFaultsAndEscalatesAfterTheReferee) {
  // GIVEN a referee that ends at 6 s, drone 1 that exits on its own 1 s later, and drone 0
  // that hangs (ignores SIGTERM)
  LaunchFixture f;
  f.clock.on_advance = [&](std::int64_t now) {
    const double t = NsToSeconds(now - kT0_ns);
    if (t >= 6.0) f.processes.End(f.Pid("referee"), 0);
    if (t >= 7.0 && f.Pid("drone_1") > 0) f.processes.End(f.Pid("drone_1"), 0);
    if (f.Pid("drone_0") > 0) f.processes.ignores_term[f.Pid("drone_0")] = true;
  };
  f.launcher->Run();
  // THEN the referee started first, drones 0 and 2 at once, drone 1 after its 2 s delay
  ASSERT_EQ(f.processes.spawned.size(), 4u);
  EXPECT_EQ(f.processes.spawned[0].argv.front(), "referee");
  EXPECT_EQ(f.processes.spawned[1].argv.front(), "drone_0");
  EXPECT_EQ(f.processes.spawned[2].argv.front(), "drone_2");
  EXPECT_EQ(f.processes.spawned[3].argv.front(), "drone_1");
  EXPECT_NEAR(f.processes.spawned[3].t_s, 2.0, 0.02);
  // AND the faults, in time order whatever their order in the file: SIGKILL to drone 2 at 1 s,
  // SIGSTOP then SIGCONT to drone 0 at 3 s and 4 s
  ASSERT_GE(f.processes.signals.size(), 3u);
  EXPECT_EQ(f.processes.signals[0].sig, SIGKILL);
  EXPECT_EQ(f.processes.signals[0].pid, f.Pid("drone_2"));
  EXPECT_NEAR(f.processes.signals[0].t_s, 1.0, 0.02);
  EXPECT_EQ(f.processes.signals[1].sig, SIGSTOP);
  EXPECT_NEAR(f.processes.signals[1].t_s, 3.0, 0.02);
  EXPECT_EQ(f.processes.signals[2].sig, SIGCONT);
  EXPECT_NEAR(f.processes.signals[2].t_s, 4.0, 0.02);
  ASSERT_EQ(f.launcher->Faults().size(), 3u);
  EXPECT_EQ(f.launcher->Faults()[0].action, "kill");
  // AND after the referee's end the hanging drone got the grace (4 s), SIGTERM, then SIGKILL
  // 3 s later; drone 1, gone by itself, got nothing
  EXPECT_EQ(f.SignalsTo("drone_0"), (std::vector<int>{SIGSTOP, SIGCONT, SIGTERM, SIGKILL}));
  EXPECT_TRUE(f.SignalsTo("drone_1").empty());
  const auto& sig = f.processes.signals;
  EXPECT_NEAR(sig[sig.size() - 2].t_s, 10.0, 0.05);
  EXPECT_NEAR(sig.back().t_s, 13.0, 0.05);
  // AND how each ended: the scheduled kill is expected, the launcher's SIGKILL of a hung
  // process is a crash, clean exits are not
  std::map<std::string, ProcessOutcome> by_name;
  for (const ProcessOutcome& o : f.launcher->Outcomes()) by_name[o.name] = o;
  ASSERT_EQ(by_name.size(), 4u);
  EXPECT_TRUE(by_name["drone_2"].expected);
  EXPECT_EQ(EndingOf(by_name["drone_2"]), Ending::kFaultKilled);
  EXPECT_FALSE(IsCrash(by_name["drone_2"]));
  EXPECT_EQ(EndingOf(by_name["drone_0"]), Ending::kHung);
  EXPECT_TRUE(IsCrash(by_name["drone_0"]));
  EXPECT_EQ(EndingOf(by_name["drone_1"]), Ending::kClean);
  EXPECT_FALSE(IsCrash(by_name["referee"]));
  // AND everything is in launch_events.csv
  EXPECT_TRUE(fs::exists(f.dir / kLaunchEventsFile));
}

TEST(LauncherTest, CtrlCForwardsSigintOnceAndASecondKillsEverything) {
  // GIVEN a run interrupted at 1.5 s, where only the referee exits on SIGINT, and again at 2 s
  LaunchFixture f;
  f.scenario.launch.faults.clear();
  f.clock.on_advance = [&](std::int64_t now) {
    const double t = NsToSeconds(now - kT0_ns);
    if (f.Pid("referee") > 0) f.processes.exits_on_int[f.Pid("referee")] = true;
    f.interrupts = t >= 2.0 ? 2 : t >= 1.5 ? 1 : 0;
  };
  f.launcher->Run();
  // THEN every live drone got SIGINT at 1.5 s, then SIGKILL at 2 s; drone 1 (delayed) was
  // never started; the run ended at 2 s, not after the grace
  EXPECT_EQ(f.SignalsTo("drone_0"), (std::vector<int>{SIGINT, SIGKILL}));
  EXPECT_EQ(f.SignalsTo("referee"), (std::vector<int>{SIGINT}));
  EXPECT_EQ(f.Pid("drone_1"), -1);
  EXPECT_NEAR(NsToSeconds(f.clock.NowNs() - kT0_ns), 2.0, 0.05);
}

TEST(LauncherTest, AClockOffsetFaultIsTheDronesCommandLineFromItsStart) {
  // GIVEN drone 1 of a scenario with a -100 ms clock offset
  Scenario s;
  s.mission.num_pursuers = 2;
  s.launch.start_delay_s = {0.0, 0.0, 0.0};
  s.launch.faults = {{0.0, 1, FaultEvent::Action::kClockOffset, -100.0}};
  const std::vector<Child> children = PlanChildren(s, "/s.yaml", "/bin", "/run", 7, false);
  // THEN the referee and three drones are planned, and only drone 1 runs with the offset
  ASSERT_EQ(children.size(), 4u);
  EXPECT_EQ(children[0].argv.front(), "/bin/sprr_referee");
  const auto has_offset = [](const Child& c) {
    const auto it = std::find(c.argv.begin(), c.argv.end(), "--clock-offset-ms");
    return it != c.argv.end() && it + 1 != c.argv.end() && *(it + 1) == "-100.000";
  };
  EXPECT_TRUE(has_offset(children[2]));
  EXPECT_FALSE(has_offset(children[1]));
  EXPECT_FALSE(has_offset(children[3]));
  // AND the launcher records it as applied, without sending a signal
  LaunchFixture f;
  f.scenario.launch.faults = s.launch.faults;
  f.clock.on_advance = [&](std::int64_t now) {
    if (now >= kT0_ns + kNsPerS) f.processes.End(f.Pid("referee"), 0);
    for (const char* d : {"drone_0", "drone_1", "drone_2"})
      if (now >= kT0_ns + kNsPerS && f.Pid(d) > 0) f.processes.End(f.Pid(d), 0);
  };
  f.launcher->Run();
  ASSERT_EQ(f.launcher->Faults().size(), 1u);
  EXPECT_EQ(f.launcher->Faults()[0].action, "clock_offset");
  EXPECT_TRUE(f.processes.signals.empty());
}

TEST(LauncherTest, PinnedDronesTickInGroupsOfTheirCoreEvenlyApart) {
  // GIVEN 17 drones on 2 CPUs (drone k on CPU k mod 2: 9 and 8 a core)
  for (const int group : {1, 2, 3, 5, 9, 17}) {
    std::map<double, std::vector<int>> by_phase;
    for (int k = 0; k < 17; ++k) {
      const double phase = GroupTickPhase(k, 17, 2, group);
      ASSERT_GE(phase, 0.0) << k;
      ASSERT_LT(phase, 1.0) << k;
      by_phase[phase].push_back(k);
    }
    // THEN a phase's drones share one core, at most `group` of them, and each core's drones
    // fill as few phases as that allows (9 drones a core in groups of 3: 3 phases)
    const int per_phase_max = std::min(group, 9);
    const std::size_t phases = 2 * static_cast<std::size_t>((9 + group - 1) / group);
    std::size_t used = 0;
    for (const auto& [phase, drones] : by_phase) {
      EXPECT_LE(static_cast<int>(drones.size()), per_phase_max) << group << " at " << phase;
      for (const int k : drones) EXPECT_EQ(k % 2, drones.front() % 2) << group << " at " << phase;
      ++used;
    }
    EXPECT_GE(used, phases - 1) << group;  // the smaller core may leave its last group empty
    EXPECT_LE(used, phases) << group;
    // AND the phases are evenly apart: the possible ones are multiples of 1 / phases
    for (const auto& entry : by_phase) {
      const double slots = entry.first * static_cast<double>(phases);
      EXPECT_NEAR(slots, std::round(slots), 1e-9) << group;
    }
  }
  // AND the cores' groups interleave: in groups of 3, core 0's at 0, 1/3, 2/3, core 1's at
  // 1/6, 1/2, 5/6
  EXPECT_DOUBLE_EQ(GroupTickPhase(0, 17, 2, 3), 0.0);
  EXPECT_DOUBLE_EQ(GroupTickPhase(1, 17, 2, 3), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(GroupTickPhase(6, 17, 2, 3), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(GroupTickPhase(16, 17, 2, 3), 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(GroupTickPhase(15, 17, 2, 3), 5.0 / 6.0);
  // AND one group a core is all of a core's drones on one phase, the cores half a period apart
  EXPECT_DOUBLE_EQ(GroupTickPhase(4, 5, 2, 3), 0.0);
  EXPECT_DOUBLE_EQ(GroupTickPhase(3, 5, 2, 3), 0.5);
  // AND on one CPU the 5 drones are a fifth of the period apart, and on 8 CPUs too (alone on
  // their cores, spread over the cores in use, not bunched into 5/8 of the period)
  for (const int cpus : {1, 8})
    for (int k = 0; k < 5; ++k)
      EXPECT_DOUBLE_EQ(GroupTickPhase(k, 5, cpus, 1), k / 5.0) << cpus << " CPUs, drone " << k;
}

TEST(LauncherTest, ControlLoopsAreRealTimeUnlessTooManyDronesShareTheHost) {
  Scenario s;
  // A few drones a core: sprr_agent's default (real time) stands; an explicit choice always.
  s.mission.num_pursuers = 1;
  EXPECT_EQ(ControlPriorityFor(s, -1, 2, true), -1);
  EXPECT_EQ(ControlPriorityFor(s, 7, 2, true), 7);
  EXPECT_EQ(ControlPriorityFor(s, 0, 2, true), 0);
  // Up to kMaxRealtimeDronesPerCore drones a core: real time
  s.mission.num_pursuers = 2 * kMaxRealtimeDronesPerCore - 1;  // + the evader, on 2 cores
  EXPECT_EQ(ControlPriorityFor(s, -1, 2, true), -1);
  // More: normally scheduled, unless asked (the largest team, 32 drones, on 2 cores)
  s.mission.num_pursuers = kMaxPursuers;
  EXPECT_EQ(ControlPriorityFor(s, -1, 2, true), 0);
  EXPECT_EQ(ControlPriorityFor(s, 20, 2, true), 20);
  s.mission.num_pursuers = kMaxRealtimeDronesPerCore;  // + the evader, on one core
  EXPECT_EQ(ControlPriorityFor(s, -1, 1, true), 0);
  EXPECT_EQ(ControlPriorityFor(s, -1, 2, true), -1);
  // Drones an outside program flies do not run on this host.
  s.external = {0};
  EXPECT_EQ(LocalDrones(s), kMaxRealtimeDronesPerCore);
  EXPECT_EQ(ControlPriorityFor(s, -1, 1, true), -1);
  // With a discovery server (a drone checks the server's lease alone): up to
  // kMaxRealtimeDronesPerCoreWithServer a core, so swarm32 on 2 cores runs real time
  s.external.clear();
  s.network.discovery = NetworkConfig::Discovery::kServer;
  s.mission.num_pursuers = kMaxPursuers;
  EXPECT_EQ(ControlPriorityFor(s, -1, 2, true), -1);
  EXPECT_EQ(ControlPriorityFor(s, 0, 2, true), 0);
  s.mission.num_pursuers = kMaxRealtimeDronesPerCoreWithServer;  // + the evader, on one core
  EXPECT_EQ(ControlPriorityFor(s, -1, 1, true), 0);
  EXPECT_EQ(ControlPriorityFor(s, -1, 2, true), -1);
}

TEST(LauncherTest, AutoTickGroupsPutACrowdedCoreOnItsFewestPhasesOfAtMostTheLargestGroup) {
  // Up to kOwnPhaseDronesPerCore drones a core: each its own phase (the default run)
  EXPECT_EQ(AutoTickGroup(5, 2), 1);
  EXPECT_EQ(AutoTickGroup(2 * kOwnPhaseDronesPerCore, 2), 1);
  EXPECT_EQ(AutoTickGroup(24, 8), 1);
  // More, up to kMaxAutoTickGroup a core: all of a core's drones on one phase (swarm16)
  EXPECT_EQ(AutoTickGroup(2 * kOwnPhaseDronesPerCore + 1, 2), kOwnPhaseDronesPerCore + 1);
  EXPECT_EQ(AutoTickGroup(8, 2), 4);
  EXPECT_EQ(AutoTickGroup(17, 2), 9);
  EXPECT_EQ(AutoTickGroup(2 * kMaxAutoTickGroup, 2), kMaxAutoTickGroup);
  // Beyond: the fewest phases of at most that many, as even as whole groups go (swarm32)
  EXPECT_EQ(AutoTickGroup(2 * kMaxAutoTickGroup + 1, 2), 5);
  EXPECT_EQ(AutoTickGroup(32, 2), 8);
  EXPECT_EQ(AutoTickGroup(33, 2), 9);
  EXPECT_EQ(AutoTickGroup(32, 1), 8);
  EXPECT_EQ(AutoTickGroup(kMaxDrones, 1), 8);
  for (int drones = 1; drones <= kMaxDrones; ++drones)
    for (const int cores : {1, 2, 3, 4}) {
      const int group = AutoTickGroup(drones, cores);
      const int per_core = (drones + cores - 1) / cores;
      const int phases = (per_core + group - 1) / group;
      const std::string where =
          std::to_string(drones) + " drones, " + std::to_string(cores) + " cores";
      EXPECT_EQ(group > 1, per_core > kOwnPhaseDronesPerCore) << where;
      if (group == 1) continue;
      EXPECT_LE(group, kMaxAutoTickGroup) << where;
      // the fewest phases groups of kMaxAutoTickGroup need, and no group larger than they need
      EXPECT_EQ(phases, (per_core + kMaxAutoTickGroup - 1) / kMaxAutoTickGroup) << where;
      EXPECT_GE(group * phases, per_core) << where;
      EXPECT_LT(group * phases - per_core, phases) << where;  // one fewer a group would not do
    }
}

TEST(LauncherTest, TellsACrashFromAnExitWithAReason) {
  // GIVEN how processes may end
  const auto outcome = [](int drone, bool exited, int code, int sig) {
    ProcessOutcome o;
    o.drone = drone;
    o.exited = exited;
    o.exit_code = code;
    o.signal = sig;
    return o;
  };
  // THEN a drone that exits 3 (it never heard the start or the end) ended with a reason, not a
  // crash; a signal nobody sent is a crash; a non-zero exit of its own is a failure
  EXPECT_EQ(EndingOf(outcome(4, true, 3, 0)), Ending::kNoVerdict);
  EXPECT_FALSE(IsCrash(outcome(4, true, 3, 0)));
  EXPECT_EQ(EndingOf(outcome(-1, true, 3, 0)), Ending::kFailed);  // the referee has no such code
  EXPECT_EQ(EndingOf(outcome(1, false, 0, SIGSEGV)), Ending::kCrashed);
  EXPECT_TRUE(IsCrash(outcome(1, false, 0, SIGABRT)));
  EXPECT_EQ(EndingOf(outcome(1, true, 1, 0)), Ending::kFailed);
  EXPECT_TRUE(IsCrash(outcome(1, true, 2, 0)));
  EXPECT_EQ(EndingOf(outcome(2, true, 4, 0)), Ending::kRefused);
  EXPECT_FALSE(IsCrash(outcome(2, true, 4, 0)));
}

/// Network faults as the launcher hands them over, with their times.
class FakeNetwork : public NetworkFaults {
 public:
  explicit FakeNetwork(Clock* clock) : clock_(clock) {}
  std::string Apply(const FaultEvent& f, int index) override {
    done.push_back({NsToSeconds(clock_->NowNs() - kT0_ns), std::string(ToString(f.action)), index});
    return std::string(ToString(f.action)) + " applied";
  }
  std::string Undo(const FaultEvent& f, int index) override {
    done.push_back(
        {NsToSeconds(clock_->NowNs() - kT0_ns), std::string(ToString(f.action)) + "_end", index});
    return std::string(ToString(f.action)) + " undone";
  }
  struct Done {
    double t_s;
    std::string what;
    int index;
  };
  std::vector<Done> done;

 private:
  Clock* clock_;
};

Scenario TwoHosts() {
  Scenario s;
  s.mission.num_pursuers = 2;
  s.launch.start_delay_s = {0.0, 0.0, 0.0};
  s.launch.shutdown_grace_s = 4.0;
  s.hosts = {{"a", "10.77.0.1", true, {}, {0}}, {"b", "10.77.0.2", false, {}, {1, 2}}};
  FaultEvent cut;
  cut.at_s = 1.0;
  cut.until_s = 3.0;
  cut.action = FaultEvent::Action::kCut;
  cut.hosts = {"b"};
  FaultEvent partition = cut;
  partition.action = FaultEvent::Action::kPartition;
  partition.at_s = 2.0;
  partition.until_s = 6.0;  // after the mission's end (5 s), within the grace
  FaultEvent loss = cut;
  loss.action = FaultEvent::Action::kLoss;
  loss.at_s = 8.0;  // after the end: never applied
  loss.until_s = 9.0;
  loss.percent = 20.0;
  s.launch.faults = {cut, partition, loss};
  return s;
}

TEST(LauncherTest, NetworkFaultsAreAppliedAndUndoneOnTimeAndAnEndOutlivesTheMission) {
  // GIVEN two hosts, a cut of b from 1 to 3 s, a partition of b from 2 to 6 s and a loss from
  // 8 s; the referee ends at 5 s, the drones at 7 s
  LaunchFixture f;
  f.scenario = TwoHosts();
  FakeNetwork network(&f.clock);
  f.launcher->SetNetwork(&network);
  f.clock.on_advance = [&](std::int64_t now) {
    const double t = NsToSeconds(now - kT0_ns);
    if (t >= 5.0) f.processes.End(f.Pid("referee"), 0);
    for (const char* d : {"drone_0", "drone_1", "drone_2"})
      if (t >= 7.0 && f.Pid(d) > 0) f.processes.End(f.Pid(d), 0);
  };
  f.launcher->Run();
  // THEN cut, partition, the cut's end and the partition's end came in time order, each at its
  // time; the partition ended during the grace (so the far side can hear the verdict); the loss
  // due after the end was never applied, so it is never undone either
  ASSERT_EQ(network.done.size(), 4u);
  const std::vector<std::string> order = {"cut", "partition", "cut_end", "partition_end"};
  const std::vector<double> times = {1.0, 2.0, 3.0, 6.0};
  for (std::size_t i = 0; i < order.size(); ++i) {
    EXPECT_EQ(network.done[i].what, order[i]);
    EXPECT_NEAR(network.done[i].t_s, times[i], 0.02) << order[i];
  }
  // AND each is recorded with the hosts and the drones on them, for summary.json
  const auto& faults = f.launcher->Faults();
  ASSERT_EQ(faults.size(), 4u);
  EXPECT_EQ(faults[0].action, "cut");
  EXPECT_TRUE(faults[0].network());
  EXPECT_EQ(faults[0].side, (std::vector<int>{1, 2}));
  EXPECT_EQ(faults[3].action, "partition_end");
  EXPECT_TRUE(faults[3].undo);
  // AND no signal went to any drone for them
  EXPECT_EQ(f.SignalsTo("drone_1"), std::vector<int>{});
}

TEST(LauncherTest, WithoutHostsANetworkFaultIsLoggedAsSkipped) {
  LaunchFixture f;
  f.scenario = TwoHosts();
  f.clock.on_advance = [&](std::int64_t now) {
    if (now < kT0_ns + 4 * kNsPerS) return;
    for (const char* p : {"referee", "drone_0", "drone_1", "drone_2"})
      if (f.Pid(p) > 0) f.processes.End(f.Pid(p), 0);
  };
  f.launcher->Run();
  EXPECT_TRUE(f.launcher->Faults().empty());
  const std::string text = f.Events();
  EXPECT_NE(text.find("fault_cut,,skipped: this run has no hosts"), std::string::npos) << text;
}

TEST(LauncherTest, TheDiscoveryServersProfileKeepsItToItsHostsAddress) {
  // GIVEN server discovery with the server beside the referee on host 10.77.0.1
  Scenario s;
  s.mission.num_pursuers = 1;
  s.network.discovery = NetworkConfig::Discovery::kServer;
  HostConfig ground;
  ground.name = "ground";
  ground.address = "10.77.0.1";
  ground.referee = true;
  ground.discovery = {0};
  ground.drones = {0, 1};
  s.hosts = {ground};
  // THEN its profile is a server on UDPv4 alone (no shared memory), on that address only: a
  // server on every interface answered the processes of its own host at 127.0.0.1
  const std::string xml = DiscoveryServerProfile(s, 0);
  EXPECT_NE(xml.find("<discoveryProtocol>SERVER</discoveryProtocol>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<useBuiltinTransports>false</useBuiltinTransports>"), std::string::npos);
  EXPECT_NE(xml.find("<type>UDPv4</type>"), std::string::npos);
  EXPECT_NE(xml.find("<interfaceWhiteList>\n          <address>10.77.0.1</address>"),
            std::string::npos)
      << xml;
  // AND without hosts it takes network.interface, and no list where that is every interface
  s.hosts.clear();
  s.network.interface = "127.0.0.1";
  EXPECT_NE(DiscoveryServerProfile(s, 0).find("<address>127.0.0.1</address>"), std::string::npos);
  s.network.interface.clear();
  EXPECT_EQ(DiscoveryServerProfile(s, 0).find("interfaceWhiteList"), std::string::npos);
  // AND the server's lease and announcements are the team's (with Fast DDS's own, 20 s and 3 s,
  // a server started again 5 s after its death often let no late drone in)
  s.network.participant_lease_s = 2.5;
  s.network.announcement_period_s = 0.25;
  const std::string timed = DiscoveryServerProfile(s, 0);
  EXPECT_NE(timed.find("<leaseDuration><sec>2</sec><nanosec>500000000</nanosec></leaseDuration>"),
            std::string::npos)
      << timed;
  EXPECT_NE(
      timed.find("<leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>"),
      std::string::npos)
      << timed;
}

TEST(LauncherTest, TwoDiscoveryServersStartFirstEachOnItsOwnHostAndPort) {
  // GIVEN two discovery servers, the first on host ds (10.77.0.2), the second beside the
  // referee (10.77.0.1), in domain 7
  Scenario s;
  s.mission.num_pursuers = 1;
  s.launch.start_delay_s = {0.0, 0.0};
  s.network.discovery = NetworkConfig::Discovery::kServer;
  s.network.discovery_servers = 2;
  s.hosts = {{"ground", "10.77.0.1", true, {1}, {0, 1}}, {"ds", "10.77.0.2", false, {0}, {}}};
  // THEN each profile keeps its server to its own host's address, neither names the other
  // (every process is a client of both)
  for (const auto& [k, address] : {std::pair{0, "10.77.0.2"}, std::pair{1, "10.77.0.1"}}) {
    const std::string xml = DiscoveryServerProfile(s, k);
    EXPECT_NE(xml.find(std::string("<interfaceWhiteList>\n          <address>") + address),
              std::string::npos)
        << xml;
    EXPECT_EQ(xml.find("RemoteServer"), std::string::npos) << xml;
  }
  // AND both start before everybody else, each with its id, address, port and profile
  const std::vector<Child> children = PlanChildren(s, "/s.yaml", "/bin", "/run", 7, true);
  ASSERT_EQ(children.size(), 5u);
  const std::vector<std::vector<std::string>> expected = {
      {"-i", "0", "-l", "10.77.0.2", "-p", std::to_string(DiscoveryServerPort(7)), "-x",
       "/run/discovery.xml"},
      {"-i", "1", "-l", "10.77.0.1", "-p", std::to_string(DiscoveryServerPort(7) + 1), "-x",
       "/run/discovery2.xml"}};
  for (int k = 0; k < 2; ++k) {
    const Child& c = children[static_cast<std::size_t>(k)];
    EXPECT_TRUE(c.service) << k;
    EXPECT_EQ(c.drone, DiscoveryMember(k));
    EXPECT_EQ(c.name, k == 0 ? "discovery" : "discovery2");
    EXPECT_EQ(c.output_path, k == 0 ? "/run/discovery.log" : "/run/discovery2.log");
    EXPECT_EQ(std::vector<std::string>(c.argv.begin() + 1, c.argv.end()),
              expected[static_cast<std::size_t>(k)]);
  }
  EXPECT_EQ(children[2].name, "referee");
}

TEST(LauncherTest, TwoDiscoveryServersOnOneHostAreToldOf) {
  // GIVEN two servers on host ground of a hosts: run
  Scenario s;
  s.mission.num_pursuers = 1;
  s.network.discovery = NetworkConfig::Discovery::kServer;
  s.network.discovery_servers = 2;
  s.hosts = {{"ground", "10.77.0.1", true, {0, 1}, {0, 1}}, {"far", "10.77.0.2", false, {}, {2}}};
  // THEN the launcher's note names the host: losing it loses both
  EXPECT_NE(DiscoveryServersNote(s).find("both run on host 'ground'"), std::string::npos)
      << DiscoveryServersNote(s);
  // AND on two hosts, with one server, or without hosts (one machine anyway) nothing is said
  s.hosts[0].discovery = {0};
  s.hosts[1].discovery = {1};
  EXPECT_EQ(DiscoveryServersNote(s), "");
  s.hosts.clear();
  EXPECT_EQ(DiscoveryServersNote(s), "");
  s.network.discovery_servers = 1;
  s.hosts = {{"ground", "10.77.0.1", true, {0}, {0, 1, 2}}};
  EXPECT_EQ(DiscoveryServersNote(s), "");
}

/// Runs a server-discovery team (`servers` servers, services that end on SIGINT; the others end
/// at 2 s) with these faults; returns the fixture to look at.
std::unique_ptr<LaunchFixture> RunWithServerFaults(const std::vector<FaultEvent>& faults,
                                                   int servers = 1) {
  auto f = std::make_unique<LaunchFixture>();
  f->scenario.launch.faults = faults;
  f->launcher = std::make_unique<Launcher>(f->scenario, f->dir, true, &f->processes, &f->clock,
                                           [] { return 0; });
  Scenario planned;
  planned.mission.num_pursuers = 1;
  planned.launch.start_delay_s = {0.0, 0.0};
  planned.network.discovery = NetworkConfig::Discovery::kServer;
  planned.network.discovery_servers = servers;
  const std::vector<Child> plan = PlanChildren(planned, "/s.yaml", "/bin", "/run", 7, true);
  for (int k = 0; k < servers; ++k) {
    Child server = plan[static_cast<std::size_t>(k)];
    server.argv = {server.name};
    f->launcher->Add(server);
  }
  f->launcher->Add({"referee", -1, {"referee"}, "", 0.0});
  for (int k = 0; k < f->scenario.num_drones(); ++k)
    f->launcher->Add({DroneName(k), k, {DroneName(k)}, "", 0.0});
  LaunchFixture* raw = f.get();
  raw->clock.on_advance = [raw](std::int64_t now) {
    for (const char* server : {"discovery", "discovery2"})
      if (raw->Pid(server) > 0) raw->processes.exits_on_int[raw->Pid(server)] = true;
    if (now < kT0_ns + 2 * kNsPerS) return;
    for (const char* p : {"referee", "drone_0", "drone_1", "drone_2"})
      if (raw->Pid(p) > 0) raw->processes.End(raw->Pid(p), 0);
  };
  f->launcher->Run();
  return f;
}

TEST(LauncherTest, TheDiscoveryServerStartsFirstAndStopsLastAsAService) {
  // GIVEN server discovery: the plan starts with the server, listening on its address
  Scenario s;
  s.mission.num_pursuers = 1;
  s.launch.start_delay_s = {0.0, 0.0};
  s.network.discovery = NetworkConfig::Discovery::kServer;
  const std::vector<Child> children = PlanChildren(s, "/s.yaml", "/bin", "/run", 7, true);
  ASSERT_EQ(children.size(), 4u);
  EXPECT_TRUE(children[0].service);
  EXPECT_EQ(children[0].name, "discovery");
  EXPECT_NE(fs::path(children[0].argv[0]).filename(), "");
  EXPECT_EQ(
      std::vector<std::string>(children[0].argv.begin() + 1, children[0].argv.end()),
      (std::vector<std::string>{"-i", "0", "-l", "127.0.0.1", "-p",
                                std::to_string(7400 + 250 * 7 + 2), "-x", "/run/discovery.xml"}));
  // AND the port is the domain's own unless the scenario names one
  s.network.discovery_port = 11811;
  EXPECT_EQ(PlanChildren(s, "/s.yaml", "/bin", "/run", 7, true)[0].argv[6], "11811");
  // WHEN it runs with the others, which all end at 2 s (the server ends on SIGINT)
  const auto run = RunWithServerFaults({});
  const LaunchFixture& f = *run;
  // THEN it was spawned first and got SIGINT only once everything else had ended, and its
  // end counts as clean
  ASSERT_FALSE(f.processes.spawned.empty());
  EXPECT_EQ(f.processes.spawned.front().argv.front(), "discovery");
  EXPECT_EQ(f.SignalsTo("discovery"), (std::vector<int>{SIGINT}));
  for (const ProcessOutcome& o : f.launcher->Outcomes()) {
    EXPECT_EQ(EndingOf(o), Ending::kClean) << o.name;
  }
}

TEST(LauncherTest, TheDiscoveryServerCanBeFaultedAndItsScheduledKillIsNoCrash) {
  // GIVEN launch.faults stopping the server at 0.5 s, resuming it at 1 s, killing it at 1.5 s
  using A = FaultEvent::Action;
  const auto f = RunWithServerFaults({{0.5, kDiscoveryMember, A::kStop},
                                      {1.0, kDiscoveryMember, A::kResume},
                                      {1.5, kDiscoveryMember, A::kKill}});
  // THEN the server got those signals and no other, each recorded as the server's
  EXPECT_EQ(f->SignalsTo("discovery"), (std::vector<int>{SIGSTOP, SIGCONT, SIGKILL}));
  ASSERT_EQ(f->launcher->Faults().size(), 3u);
  for (const FaultRecord& r : f->launcher->Faults()) {
    EXPECT_TRUE(r.server()) << r.action;
    EXPECT_FALSE(r.network()) << r.action;
  }
  // AND its end is the fault's, no crash; the drones' ends stay clean
  for (const ProcessOutcome& o : f->launcher->Outcomes()) {
    EXPECT_FALSE(IsCrash(o)) << o.name;
    EXPECT_EQ(EndingOf(o), o.name == "discovery" ? Ending::kFaultKilled : Ending::kClean) << o.name;
  }
  // AND a server frozen to the end is woken to hear the launcher's SIGINT, and ends clean
  const auto frozen = RunWithServerFaults({{0.5, kDiscoveryMember, A::kStop}});
  EXPECT_EQ(frozen->SignalsTo("discovery"), (std::vector<int>{SIGSTOP, SIGINT, SIGCONT}));
  const std::vector<ProcessOutcome> ends = frozen->launcher->Outcomes();
  const auto server = std::find_if(ends.begin(), ends.end(),
                                   [](const ProcessOutcome& o) { return o.name == "discovery"; });
  ASSERT_NE(server, ends.end());
  EXPECT_EQ(EndingOf(*server), Ending::kClean);
}

TEST(LauncherTest, AKilledDiscoveryServerIsStartedAgainByARestartItsLogKept) {
  // GIVEN the server killed at 0.5 s and restarted at 1 s
  using A = FaultEvent::Action;
  const auto f = RunWithServerFaults(
      {{0.5, kDiscoveryMember, A::kKill}, {1.0, kDiscoveryMember, A::kRestart}});
  // THEN it was spawned twice, the second time at the restart with its log appended to, not
  // truncated; the first got the kill, the second the launcher's SIGINT at the end
  std::vector<FakeProcesses::Spawned> runs;
  for (const auto& s : f->processes.spawned)
    if (s.argv.front() == "discovery") runs.push_back(s);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_FALSE(runs[0].append);
  EXPECT_TRUE(runs[1].append);
  EXPECT_NEAR(runs[1].t_s, 1.0, 0.1);
  EXPECT_EQ(f->SignalsTo("discovery"), (std::vector<int>{SIGKILL, SIGINT}));
  // AND both faults are the server's, and the summary's processes hold both runs: the killed
  // one first (the fault's end, no crash), then the restarted one, clean like the drones
  ASSERT_EQ(f->launcher->Faults().size(), 2u);
  EXPECT_EQ(f->launcher->Faults()[1].action, "restart");
  EXPECT_TRUE(f->launcher->Faults()[1].server());
  std::vector<Ending> server_ends;
  for (const ProcessOutcome& o : f->launcher->Outcomes()) {
    if (o.name == "discovery")
      server_ends.push_back(EndingOf(o));
    else
      EXPECT_EQ(EndingOf(o), Ending::kClean) << o.name;
  }
  EXPECT_EQ(server_ends, (std::vector<Ending>{Ending::kFaultKilled, Ending::kClean}));
  // AND a restart at the kill's own time waits for the kill's end, then starts it again
  const auto at_once = RunWithServerFaults(
      {{0.5, kDiscoveryMember, A::kKill}, {0.5, kDiscoveryMember, A::kRestart}});
  EXPECT_EQ(at_once->SignalsTo("discovery"), (std::vector<int>{SIGKILL, SIGINT}));
  EXPECT_EQ(at_once->launcher->Faults().size(), 2u);
  // AND a restart of a server still running is skipped and logged, not a second server
  const auto running = RunWithServerFaults({{1.0, kDiscoveryMember, A::kRestart}});
  EXPECT_EQ(running->processes.spawned.front().argv.front(), "discovery");
  EXPECT_EQ(std::count_if(running->processes.spawned.begin(), running->processes.spawned.end(),
                          [](const auto& s) { return s.argv.front() == "discovery"; }),
            1);
  EXPECT_TRUE(running->launcher->Faults().empty());
  const std::string events = running->Events();
  EXPECT_NE(events.find("fault_restart,,skipped: 'discovery' is still running"), std::string::npos)
      << events;
}

TEST(LauncherTest, AFaultOfTheSecondDiscoveryServerIsItsAlone) {
  // GIVEN two servers and a kill of the second (process: discovery2) at 1 s
  const auto f = RunWithServerFaults({{1.0, DiscoveryMember(1), FaultEvent::Action::kKill}}, 2);
  // THEN the second got the kill and the first only the launcher's SIGINT at the end
  EXPECT_EQ(f->SignalsTo("discovery2"), (std::vector<int>{SIGKILL}));
  EXPECT_EQ(f->SignalsTo("discovery"), (std::vector<int>{SIGINT}));
  ASSERT_EQ(f->launcher->Faults().size(), 1u);
  EXPECT_TRUE(f->launcher->Faults()[0].server());
  EXPECT_EQ(f->launcher->Faults()[0].drone, DiscoveryMember(1));
  // AND the kill is the fault's, no crash; the first server ends clean
  for (const ProcessOutcome& o : f->launcher->Outcomes()) {
    EXPECT_FALSE(IsCrash(o)) << o.name;
    EXPECT_EQ(EndingOf(o), o.name == "discovery2" ? Ending::kFaultKilled : Ending::kClean)
        << o.name;
  }
}

}  // namespace
}  // namespace sprr::agents

namespace sprr::agents {
namespace {

/// Records the commands the launcher runs instead of running them.
class RecordedCommands final : public CommandRunner {
 public:
  int Run(const std::vector<std::string>& argv, std::string* output) override {
    runs.push_back(argv);
    *output = fail ? "openssl: no such file" : "";
    return fail ? 2 : 0;
  }
  std::vector<std::vector<std::string>> runs;
  bool fail = false;
};

/// The value after `flag` in argv ("" if absent).
std::string ArgAfter(const std::vector<std::string>& argv, const std::string& flag) {
  const auto it = std::find(argv.begin(), argv.end(), flag);
  return it != argv.end() && it + 1 != argv.end() ? *(it + 1) : "";
}

TEST(SecuredLaunchTest, AFreshPkiPerRunAndEachHostGetsOnlyItsOwnMembersKeys) {
  // GIVEN a secured scenario of 2 pursuers and the evader on two hosts
  Scenario s;
  s.security = true;
  s.mission.num_pursuers = 2;
  s.launch.start_delay_s = {0.0, 0.0, 0.0};
  HostConfig ground{"ground", "10.77.0.1", true, {}, {0, 1}};
  HostConfig far{"far", "10.77.0.2", false, {}, {2}};
  s.hosts = {ground, far};
  // WHEN the launcher prepares its PKI without --pki
  RecordedCommands commands;
  const fs::path pki = PreparePki(s, {}, "/run", "/bin/sprr-make-pki.sh", &commands);
  // THEN it makes a fresh one in the run folder for every drone, then one bundle per host with
  // that host's members only
  EXPECT_EQ(pki, fs::path("/run/pki"));
  ASSERT_EQ(commands.runs.size(), 3u);
  EXPECT_EQ(commands.runs[0], (std::vector<std::string>{"/bin/sprr-make-pki.sh", "--out",
                                                        "/run/pki", "--drones", "3"}));
  EXPECT_EQ(commands.runs[1],
            (std::vector<std::string>{"/bin/sprr-make-pki.sh", "--bundle", "/run/pki", "--to",
                                      "/run/pki/hosts/ground", "referee", "drone0", "drone1"}));
  EXPECT_EQ(commands.runs[2],
            (std::vector<std::string>{"/bin/sprr-make-pki.sh", "--bundle", "/run/pki", "--to",
                                      "/run/pki/hosts/far", "drone2"}));
  // AND every process is told its own host's bundle
  const std::vector<Child> children =
      PlanChildren(s, "/s.yaml", "/bin", "/run", 7, true, nullptr, pki);
  ASSERT_EQ(children.size(), 4u);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(ArgAfter(children[static_cast<std::size_t>(i)].argv, "--pki"),
              "/run/pki/hosts/ground")
        << children[static_cast<std::size_t>(i)].name;
  EXPECT_EQ(ArgAfter(children[3].argv, "--pki"), "/run/pki/hosts/far");

  // WHEN an existing PKI is given THEN only the bundles are made from it
  RecordedCommands given;
  EXPECT_EQ(PreparePki(s, "/keys", "/run", "/bin/sprr-make-pki.sh", &given), fs::path("/keys"));
  ASSERT_EQ(given.runs.size(), 2u);
  EXPECT_EQ(ArgAfter(given.runs[0], "--bundle"), "/keys");
  // WHEN make-pki.sh fails THEN the error names the command and its output
  RecordedCommands broken;
  broken.fail = true;
  try {
    PreparePki(s, {}, "/run", "/bin/sprr-make-pki.sh", &broken);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'/bin/sprr-make-pki.sh --out /run/pki --drones 3' "
                                         "failed: openssl: no such file"),
              std::string::npos)
        << e.what();
  }
}

TEST(ExternalLaunchTest, TheLauncherLeavesExternalDronesOutAndWritesHowToJoin) {
  // GIVEN 2 pursuers and the evader, the evader left to an outside program, on a small map
  Scenario s;
  s.mission.num_pursuers = 2;
  s.launch.start_delay_s = {0.0, 0.0, 0.0};
  s.external = {2};
  StartConfig start;
  start.pursuers = {Eigen::Vector3d(1, 2, 1.5), Eigen::Vector3d(3, 2, 1.5)};
  start.evader = Eigen::Vector3d(20, 21.5, 2.25);
  perception::World world;
  world.bounds = s.world.bounds;
  world.points = {Eigen::Vector3f(5, 5, 1), Eigen::Vector3f(6, 5, 1)};
  // WHEN the children are planned THEN the referee and the pursuers only
  const std::vector<Child> children = PlanChildren(s, "/s.yaml", "/bin", "/run", 7, true);
  ASSERT_EQ(children.size(), 3u);
  EXPECT_EQ(children[1].drone, 0);
  EXPECT_EQ(children[2].drone, 1);
  // WHEN the external file is written
  const fs::path dir = fs::path(::testing::TempDir()) / "sprr_external_launch";
  fs::remove_all(dir);
  fs::create_directories(dir);
  WriteExternalFile(s, start, world, 37, dir, {});
  std::ifstream in(dir / kExternalFile);
  const nlohmann::json j = nlohmann::json::parse(in);
  // THEN it says the domain, where to start, as whom, and the map is next to it
  EXPECT_EQ(j["domain_id"], 37);
  ASSERT_EQ(j["external"].size(), 1u);
  const nlohmann::json& me = j["external"][0];
  EXPECT_EQ(me["id"], 2);
  EXPECT_EQ(me["role"], "evader");
  EXPECT_EQ(me["role_octet"], 1);
  EXPECT_EQ(me["participant_id"], DroneParticipantId(2));
  EXPECT_EQ(me["partition"], "drone2");
  EXPECT_EQ(me["start_m"], nlohmann::json::array({20.0, 21.5, 2.25}));
  ASSERT_EQ(j["team"].size(), 3u);
  // AND every drone's start, for the planes of the starts a pursuer keeps until it is heard
  EXPECT_EQ(j["team"][2]["start_m"], me["start_m"]);
  EXPECT_EQ(
      j["team"][0]["start_m"],
      nlohmann::json::array({start.pursuers[0].x(), start.pursuers[0].y(), start.pursuers[0].z()}));
  EXPECT_EQ(j["network"]["state_liveliness_lease_s"], s.network.liveliness_lease_s);
  EXPECT_TRUE(j["network"]["state_multicast"].is_null());  // unicast unless the scenario says
  EXPECT_EQ(j["limits"]["v_max_mps"], s.mission.v_max_mps);
  EXPECT_EQ(j["security"], false);
  EXPECT_EQ(perception::LoadPcd((dir / kExternalMapFile).string(), s.world.bounds).size(), 2u);
}

TEST(ExternalLaunchTest, AChosenDomainIsOneNobodyOnThisHostUses) {
  // GIVEN domains 5 and 6 in use
  const auto busy = [](int d) {
    return d == 5 || d == 6 ? std::optional<int>(7000) : std::nullopt;
  };
  // THEN the first quiet one from 5 on is 7, and the search wraps within the fresh range
  EXPECT_EQ(QuietDomain(5, busy), 7);
  EXPECT_EQ(QuietDomain(200, [](int d) { return d == 200 ? std::optional<int>(1) : std::nullopt; }),
            1);
  EXPECT_THROW(QuietDomain(3, [](int) { return std::optional<int>(1); }), std::runtime_error);
  // AND a real participant's port (bound here as Fast DDS would) makes its domain busy
  const int domain = 17;  // its ports lie below the ephemeral range (32768 on)
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(MetatrafficUnicastPort(domain, 3) + 1));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
  EXPECT_EQ(BusyDomainPort(domain), MetatrafficUnicastPort(domain, 3) + 1);
  close(fd);
  EXPECT_EQ(BusyDomainPort(domain), std::nullopt);
  // AND so does the domain's discovery server (two server runs on one host met at one server)
  const int server = socket(AF_INET, SOCK_DGRAM, 0);
  address.sin_port = htons(static_cast<std::uint16_t>(DiscoveryServerPort(domain)));
  ASSERT_EQ(bind(server, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
  EXPECT_EQ(BusyDomainPort(domain), DiscoveryServerPort(domain));
  close(server);
}

}  // namespace
}  // namespace sprr::agents
