// The distributed stack end to end: sprr_launch runs the referee and one sprr_agent process per
// drone over Fast DDS on loopback (UDPv4 only, initial peers 127.0.0.1), in real time. Each test
// uses a DDS domain no other test uses (220..229) and a fresh run folder; the launcher kills
// only its own children, and each test ends any process it started itself.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/replay.h"
#include "sprr/agents/core/run_files.h"
#include "sprr/agents/launch/launcher.h"
#include "support/process.h"
#include "support/repo.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;

using test::RepoRoot;

std::string ReadFile(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The default scenario with its airframe made absolute and the launch section replaced.
fs::path WriteScenario(const fs::path& dir, const std::string& start_delays,
                       const std::string& faults, double peer_wait_s = 20.0, int pursuers = 4,
                       int t_limit_s = 120, const std::string& extra_yaml = "") {
  std::string text = ReadFile(RepoRoot() / "deploy/scenarios/default.yaml");
  text = std::regex_replace(text, std::regex("pursuers: 4 "),
                            "pursuers: " + std::to_string(pursuers) + " ");
  text = std::regex_replace(text, std::regex("t_limit_s: 120 "),
                            "t_limit_s: " + std::to_string(t_limit_s) + " ");
  text = std::regex_replace(text, std::regex("wait_s: 20 "),
                            "wait_s: " + std::to_string(peer_wait_s) + " ");
  text = std::regex_replace(text, std::regex("airframe: \\.\\./airframes/default\\.yaml"),
                            "airframe: " + (RepoRoot() / "deploy/airframes/default.yaml").string());
  text = std::regex_replace(text, std::regex("start_delay_s: \\{\\}"),
                            "start_delay_s: " + start_delays);
  text = std::regex_replace(text, std::regex("faults: \\[\\]"), "faults: " + faults);
  // The default scenario is secured; a test's own security line replaces that one.
  if (extra_yaml.find("security:") != std::string::npos)
    text = std::regex_replace(text, std::regex("\nsecurity: on"), "\n");
  text += extra_yaml;
  fs::create_directories(dir);
  const fs::path path = dir / "scenario.yaml";
  std::ofstream(path) << text;
  return path;
}

// Runs a command to completion; returns its exit code (128 + signal if killed, -2 if it
// outlived the longest mission a test plans, with the launcher's own grace periods).
int RunCommand(const std::vector<std::string>& args, const fs::path& log) {
  return test::RunProcess(args, log, std::chrono::seconds(600));
}

struct LaunchRun {
  int exit_code = -1;
  nlohmann::json summary;
  fs::path dir;
};

/// A test's folder, emptied.
fs::path FreshFolder(const std::string& name) {
  const fs::path base = fs::path(::testing::TempDir()) / ("sprr_launch_" + name);
  fs::remove_all(base);
  fs::create_directories(base);
  return base;
}

/// Runs sprr_launch on a scenario file (with extra_args), in a run folder beside it.
LaunchRun LaunchScenario(const fs::path& scenario, int domain,
                         const std::vector<std::string>& extra_args = {}) {
  LaunchRun run;
  run.dir = scenario.parent_path() / "run";
  fs::remove_all(run.dir);
  std::vector<std::string> args = {(test::BinDir() / "sprr_launch").string(),
                                   scenario.string(),
                                   "--out",
                                   run.dir.string(),
                                   "--domain",
                                   std::to_string(domain)};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  run.exit_code = RunCommand(args, scenario.parent_path() / "launch.log");
  const fs::path summary = run.dir / "summary.json";
  if (fs::exists(summary)) run.summary = nlohmann::json::parse(ReadFile(summary), nullptr, false);
  return run;
}

/// extra_yaml is appended to the scenario (e.g. "security: on"), extra_args to the launcher's
/// command line. The test's folder is not emptied (it may hold the test's PKI).
LaunchRun Launch(const std::string& name, int domain, const std::string& start_delays = "{}",
                 const std::string& faults = "[]", double peer_wait_s = 20.0, int pursuers = 4,
                 int t_limit_s = 120, const std::string& extra_yaml = "",
                 const std::vector<std::string>& extra_args = {}) {
  const fs::path base = fs::path(::testing::TempDir()) / ("sprr_launch_" + name);
  fs::create_directories(base);
  return LaunchScenario(
      WriteScenario(base, start_delays, faults, peer_wait_s, pursuers, t_limit_s, extra_yaml),
      domain, extra_args);
}

/// sprr_rogue processes of one test, each with its own log in the test's folder; ended with
/// SIGINT (and reaped) when the test is over, however it ends.
class Rogues {
 public:
  Rogues(fs::path folder, fs::path scenario, int domain)
      : folder_(std::move(folder)), scenario_(std::move(scenario)), domain_(domain) {}
  ~Rogues() { Stop(); }
  /// SIGINT to each (they print what they sent and exit), then reaps them.
  void Stop() {
    for (const auto& [name, pid] : pids_) kill(pid, SIGINT);
    for (const auto& [name, pid] : pids_) {
      int status = 0;
      waitpid(pid, &status, 0);
      endings_[name] = test::ExitCode(status);
    }
    pids_.clear();
  }
  /// After Stop: each rogue's exit code (128 + signal if one killed it), by name.
  const std::map<std::string, int>& Endings() const { return endings_; }
  fs::path Log(const std::string& name) const { return folder_ / ("rogue_" + name + ".log"); }
  Rogues(const Rogues&) = delete;
  Rogues& operator=(const Rogues&) = delete;

  /// Starts one with these arguments (after --scenario, --domain and --duration 200); its
  /// output goes to rogue_<name>.log.
  void Start(const std::string& name, const std::vector<std::string>& args) {
    std::vector<std::string> argv = {(test::BinDir() / "sprr_rogue").string(),
                                     "--scenario",
                                     scenario_.string(),
                                     "--domain",
                                     std::to_string(domain_),
                                     "--duration",
                                     "200"};
    argv.insert(argv.end(), args.begin(), args.end());
    const pid_t pid = test::StartProcess(argv, Log(name));
    if (pid > 0) pids_.emplace_back(name, pid);
  }

 private:
  fs::path folder_;
  fs::path scenario_;
  int domain_;
  std::vector<std::pair<std::string, pid_t>> pids_;
  std::map<std::string, int> endings_;
};

/// Every row of a drone's CSV log as (t, position).
std::vector<std::pair<double, Eigen::Vector3d>> LoggedPositions(const fs::path& csv) {
  std::vector<std::pair<double, Eigen::Vector3d>> rows;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header: t_s,id,role,x,y,z,...
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string t_s, id, role, x, y, z;
    if (std::getline(row, t_s, ',') && std::getline(row, id, ',') && std::getline(row, role, ',') &&
        std::getline(row, x, ',') && std::getline(row, y, ',') && std::getline(row, z, ','))
      rows.emplace_back(std::stod(t_s), Eigen::Vector3d(std::stod(x), std::stod(y), std::stod(z)));
  }
  return rows;
}

/// Where a drone was at mission time t, from its own CSV log (the first row at or after t).
std::optional<Eigen::Vector3d> LoggedPosition(const fs::path& csv, double t) {
  for (const auto& [t_s, p] : LoggedPositions(csv))
    if (t_s >= t) return p;
  return std::nullopt;
}

// What every run of the default scenario must show, whatever was done to it: a summary, safety,
// no crashed process.
void ExpectSafeRun(const LaunchRun& run) {
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object()) << "no summary.json in " << run.dir << "\n"
                             << ReadFile(run.dir.parent_path() / "launch.log");
  const double r_s = s.value("r_safe_m", 0.0);
  EXPECT_GT(r_s, 0.0);
  EXPECT_GE(s.value("min_pursuer_separation_m", 0.0), 2 * r_s);
  EXPECT_GE(s.value("min_obstacle_clearance_m", 0.0), r_s);
  EXPECT_TRUE(s["crashed_processes"].is_array());
  EXPECT_TRUE(s["crashed_processes"].empty()) << s["crashed_processes"].dump();
}

// ... and a capture within the limit.
void ExpectSafeCapture(const LaunchRun& run) {
  ExpectSafeRun(run);
  const auto& s = run.summary;
  if (!s.is_object()) return;
  EXPECT_TRUE(s.value("captured", false)) << s.dump(2);
  ASSERT_TRUE(s["capture_time_s"].is_number()) << s["capture_time_s"].dump();
  EXPECT_LE(s["capture_time_s"].get<double>(), s.value("t_limit_s", 0.0));
}

TEST(LaunchTest, DefaultScenarioCapturesSafelyAndRecordsTheRun) {
  // GIVEN the default scenario: 4 pursuers and an MCP evader, each its own process
  // WHEN the launcher runs it
  const LaunchRun run = Launch("default", 220);
  // THEN the evader is captured within the limit with 2 r_s between pursuers and r_s from the
  // map, every process exits 0, and the run folder has everything a user looks at
  EXPECT_EQ(run.exit_code, 0);
  ExpectSafeCapture(run);
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  for (const auto& p : s["processes"]) {
    EXPECT_TRUE(p.value("exited", false)) << p.dump();
    EXPECT_EQ(p.value("exit_code", -1), 0) << p.dump();
  }
  EXPECT_EQ(s["processes"].size(), 6u);
  EXPECT_EQ(s.value("rejected_messages", -1), 0);
  for (const char* stage :
       {"own_region", "evader_region", "strategy", "front_end", "back_end", "replan_cycle"}) {
    ASSERT_TRUE(s["timing_ms"].contains(stage)) << stage;
    EXPECT_GT(s["timing_ms"][stage].value("count", 0), 0) << stage;
    EXPECT_LE(s["timing_ms"][stage].value("p50", 1e9), s["timing_ms"][stage].value("p99", -1.0));
  }
  EXPECT_GT(s["cpu_percent"].value("mean", 0.0), 0.0);
  EXPECT_GT(s["cpu_percent"]["by_thread"].value("control", 0.0), 0.0);
  EXPECT_LT(s["cpu_percent"].value("mean_without_vehicle_model", 1e9),
            s["cpu_percent"].value("mean", 0.0));
  for (int id = 0; id < 5; ++id) {
    const std::string k = std::to_string(id);
    EXPECT_TRUE(fs::exists(run.dir / ("drone_" + k + ".csv"))) << id;
    EXPECT_TRUE(fs::exists(run.dir / ("drone_" + k + "_timing.csv"))) << id;
  }
  for (const char* f : {"referee.csv", "events.csv", "scenario.yaml", "launch_events.csv"})
    EXPECT_TRUE(fs::exists(run.dir / f)) << f;
  // AND each drone's replay record agrees with its own logs: a state frame for every row of
  // its CSV log, at the same instant and within the replay's millimetre, and a plan for every
  // replan its report counts
  for (int id = 0; id < 5; ++id) {
    ReplayFile replay;
    std::string error;
    ASSERT_TRUE(ReadReplay((run.dir / DroneReplayFile(id)).string(), &replay, &error)) << error;
    EXPECT_FALSE(replay.cut_off) << id;
    const auto rows = LoggedPositions(run.dir / DroneStateFile(id));
    ASSERT_EQ(replay.states.size(), rows.size()) << id;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      ASSERT_NEAR(replay.states[i].t_s, rows[i].first, 1e-3) << id << " row " << i;
      ASSERT_LE((replay.states[i].p - rows[i].second).cwiseAbs().maxCoeff(), 1e-3)
          << id << " row " << i;
    }
    const nlohmann::json report = nlohmann::json::parse(ReadFile(run.dir / DroneReportFile(id)));
    EXPECT_EQ(static_cast<int>(replay.plans.size()), report.value("replans", -1)) << id;
    // AND its cores kept the kernel's own idle states (sprr_launch --cpu-latency-us off)
    EXPECT_EQ(report.value("cpu_latency_us", -2), -1) << id;
    // AND it split its CPU by thread: every part ran, and together they are the process's
    const nlohmann::json& by_thread = report["cpu_percent_by_thread"];
    double parts = 0.0;
    for (const char* part : {"control", "vehicle_model", "planner", "send", "middleware"})
      EXPECT_GT(by_thread.value(part, 0.0), 0.0) << id << " " << part;
    for (const char* part : {"control", "planner", "send", "logs", "middleware"})
      parts += by_thread.value(part, 0.0);
    EXPECT_LE(parts, report.value("cpu_percent", 0.0) + 0.01) << id;
    EXPECT_GT(parts, 0.9 * report.value("cpu_percent", 0.0)) << id;
    // AND, its control loop real time, each drone ran on one CPU: drone k on the k-th of the
    // host's (sprr_launch --pin auto), at its core's share of the period (--tick-group)
    if (report.value("control_priority", 0) > 0) {
      const std::vector<int> cpus = AllowedCpus();
      EXPECT_EQ(report.value("cpu", -2), cpus[static_cast<std::size_t>(id) % cpus.size()]) << id;
      EXPECT_NEAR(report.value("tick_phase", -1.0),
                  GroupTickPhase(id, 5, static_cast<int>(cpus.size()),
                                 AutoTickGroup(5, static_cast<int>(cpus.size()))),
                  1e-6)
          << id;
    }
  }
}

/// Rewrites a WriteScenario file to discover through `servers` discovery servers.
void UseDiscoveryServers(const fs::path& path, int servers) {
  std::string text = ReadFile(path);
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"\n  discovery: peers ", "\n  discovery: server "},
           {"\n  discovery_servers: 1 ",
            "\n  discovery_servers: " + std::to_string(servers) + " "}}) {
    EXPECT_NE(text.find(from), std::string::npos) << "default.yaml changed: " << from;
    text = std::regex_replace(text, std::regex(from), to);
  }
  std::ofstream(path) << text;
}

TEST(LaunchTest, TwoRunsThroughDiscoveryServersOnOneHostNeverHearEachOther) {
  // GIVEN two runs of the default scenario at once on this host, each discovering through its
  // own discovery server, in its own domain (a server relays clients of any domain: when both
  // servers had one port, the second could not bind and both runs' drones met at the first,
  // rejecting about 6,400 samples each from the other run's namesakes)
  const auto scenario = [](const std::string& name) {
    const fs::path path = WriteScenario(FreshFolder(name), "{}", "[]", 20.0, 4, 120,
                                        "security: off\n");  // a 2.9 server: no security
    UseDiscoveryServers(path, 1);
    return path;
  };
  const fs::path first_scenario = scenario("server_a");
  const fs::path second_scenario = scenario("server_b");
  LaunchRun first;
  std::thread other([&] { first = LaunchScenario(first_scenario, 227); });
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const LaunchRun second = LaunchScenario(second_scenario, 228);
  other.join();
  // THEN both capture safely with their servers alive to the end, and no drone of either run
  // had a sample to reject (its own report): nobody heard the other run
  for (const LaunchRun* run : {static_cast<const LaunchRun*>(&first), &second}) {
    EXPECT_EQ(run->exit_code, 0) << run->dir;
    ExpectSafeCapture(*run);
    if (!run->summary.is_object()) continue;
    const auto& processes = run->summary["processes"];
    EXPECT_TRUE(std::any_of(processes.begin(), processes.end(), [](const nlohmann::json& p) {
      return p.value("name", "") == "discovery" && p.value("ending", "") == "clean";
    })) << processes.dump();
    for (int id = 0; id < 5; ++id) {
      const nlohmann::json report =
          nlohmann::json::parse(ReadFile(run->dir / DroneReportFile(id)), nullptr, false);
      EXPECT_EQ(report.value("rejected_messages", -1), 0) << run->dir << " drone " << id;
    }
  }
}

/// Runs the default scenario discovering through `servers` servers with `faults` (of the
/// servers, the first a kill of the first server), pursuer 2 started `late_s` after the others
/// (after the kill), the referee waiting up to `peer_wait_s` for it, and a 30 s limit (a test
/// of meeting, not of capture). Expects pursuer 2 to have been heard: at the start if it came
/// before the wait ran out, else joining in flight; to have flown; no drone to have lost a peer
/// after any of the faults; and every process to have ended clean but the killed server's run.
void ExpectALateDroneToJoinAfterServerFaults(const std::string& name, int servers,
                                             const std::string& faults, int late_s,
                                             double peer_wait_s) {
  const fs::path path = WriteScenario(FreshFolder(name), "{2: " + std::to_string(late_s) + "}",
                                      faults, peer_wait_s, 4, 30, "security: off\n");
  UseDiscoveryServers(path, servers);
  // WHEN the launcher runs it
  const LaunchRun run = LaunchScenario(path, 226);
  // THEN the run is safe and pursuer 2 was there, at the start or joining in flight: the
  // referee's word and its own report
  EXPECT_TRUE(run.exit_code == 0 || run.exit_code == 1) << run.exit_code;
  ExpectSafeRun(run);
  ASSERT_TRUE(run.summary.is_object());
  const auto& s = run.summary;
  const bool in_flight = late_s > peer_wait_s;
  EXPECT_EQ(s["missing_at_start"], in_flight ? nlohmann::json::array({2}) : nlohmann::json::array())
      << s["missing_at_start"].dump();
  EXPECT_EQ(s["drones"]["2"].value("joined_late", false), in_flight) << s["drones"]["2"].dump();
  const nlohmann::json own =
      nlohmann::json::parse(ReadFile(run.dir / DroneReportFile(2)), nullptr, false);
  ASSERT_TRUE(own.is_object()) << run.dir;
  EXPECT_GT(own.value("replans", 0), 0) << own.dump();
  // AND every fault was a server's, after which no drone lost a peer; one run of the first
  // server ended by the kill, and every other process (the drones, the referee, a server
  // started again or the second) ended clean
  ASSERT_FALSE(s["faults"].empty());
  for (const auto& f : s["faults"]) {
    EXPECT_EQ(f.value("process", ""), "discovery") << f.dump();
    for (const auto& [id, lost] : f["peers_lost_after"].items())
      EXPECT_TRUE(lost.empty()) << "drone " << id << " lost " << lost.dump();
  }
  int killed = 0, first_server_runs = 0, restarts = 0;
  for (const auto& p : s["processes"]) {
    const bool fault_killed = p.value("ending", "") == "fault_killed";
    killed += fault_killed ? 1 : 0;
    first_server_runs += p["name"] == "discovery" ? 1 : 0;
    EXPECT_TRUE(p.value("ending", "") == "clean" || (fault_killed && p["name"] == "discovery"))
        << p.dump();
  }
  for (const auto& f : s["faults"]) restarts += f["action"] == "restart" ? 1 : 0;
  EXPECT_EQ(killed, 1);
  EXPECT_EQ(first_server_runs, 1 + restarts);
}

TEST(LaunchTest, ADroneStartedAfterADiscoveryServerDiedMeetsTheTeamThroughTheSecond) {
  // GIVEN two servers, the first killed 2 s after the drones started, pursuer 2 started at 8 s,
  // after the mission's start (with one server, such a drone hears nobody: no mission, exit 3)
  ExpectALateDroneToJoinAfterServerFaults(
      "second_server", 2, "[{at_s: 2.0, process: discovery, action: kill}]", 8, 6.0);
}

TEST(LaunchTest, ADroneStartedAfterTheDiscoveryServerWasStartedAgainMeetsTheTeam) {
  // GIVEN one server, killed at 5 s and started again at 10 s, 2 s before pursuer 2, which the
  // referee waits for (with Fast DDS's own 20 s server lease, such a drone heard nobody in 4
  // runs of 9 by hand: the referee started without it, and it exited 3)
  ExpectALateDroneToJoinAfterServerFaults("restarted_server", 1,
                                          "[{at_s: 5.0, process: discovery, action: kill}, "
                                          "{at_s: 10.0, process: discovery, action: restart}]",
                                          12, 20.0);
}

TEST(LaunchTest, LateDroneJoinsInFlightAndMalformedSamplesAreDroppedAndCounted) {
  // GIVEN the default scenario whose referee waits only 3 s, with pursuer 2 started 8 s after
  // the others (so after the start), a rogue process publishing malformed samples into the
  // same domain throughout the run, among them samples under drone 0's id, and a second one
  // that publishes "aborted" with the mission's epoch 12 s into the mission, and a third
  // that writes under 256 ids beyond the team from before the start, enough to fill every
  // keyed reader (security is off: the receivers' checks are the only wall)
  constexpr int kDomain = 221;
  const fs::path base = FreshFolder("late");
  const fs::path scenario =
      WriteScenario(base / "rogue", "{2: 8.0}", "[]", 3.0, 4, 120, "security: off\n");
  Rogues rogues(base, scenario, kDomain);
  rogues.Start("malformed", {"--rate", "20", "--target", "0"});
  // (From 12 s on, after pursuer 2 joined: a late joiner that hears the hijacker before the
  // referee takes the hijacker's status, which security off cannot prevent; README, Security.)
  rogues.Start("hijack", {"--mission", "abort", "--rate", "20", "--after", "12"});
  rogues.Start("flood", {"--flood-instances", "--rate", "200"});
  // WHEN the launcher runs it
  // (A 6 s wait: with 3 s, two of these runs starting at once on 2 cores had the evader ready
  // only after the wait, and the referee aborted; drone 2, 8 s late, still misses the start.)
  const LaunchRun run = Launch("late", kDomain, "{2: 8.0}", "[]", 6.0, 4, 120, "security: off\n");
  // THEN the mission started without pursuer 2, which joined in flight (heard in spite of the
  // flood); the run stays safe with
  // every process exiting 0 (none obeyed the hijacker's abort); and the malformed samples
  // were dropped and counted by their reasons. (Capture is the default run's test: in one
  // fresh-clone CI run of 5 this team closed to 0.41 m and then hovered 0.6-0.8 m from the evader
  // until the time limit, a real-time endgame stall the simulator's 1-2 % of uncaptured trials also
  // show; here it would only make a test of joining and rejecting fail by chance.)
  EXPECT_TRUE(run.exit_code == 0 || run.exit_code == 1) << run.exit_code;
  ExpectSafeRun(run);
  ASSERT_TRUE(run.summary.is_object());
  EXPECT_TRUE(run.summary.value("phase", "") == "captured" ||
              run.summary.value("phase", "") == "timeout")
      << run.summary.value("phase", "");
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  EXPECT_EQ(s["missing_at_start"], nlohmann::json::array({2})) << s["missing_at_start"].dump();
  EXPECT_TRUE(s["drones"]["2"].value("joined_late", false)) << s["drones"]["2"].dump();
  EXPECT_GT(s.value("rejected_messages", 0), 0);
  const auto& by = s["rejected_by_reason"];
  for (const char* reason : {"nan", "outside_q", "speed", "future_stamp", "unknown_role",
                             "role_mismatch", "bad_id", "oversized", "unauthorised", "spoofed_id"})
    EXPECT_GT(by.value(reason, 0), 0) << reason << ": " << by.dump();
  // (the abort, from a writer other than the one that started the epoch, is the spoofed one)
  EXPECT_NE(ReadFile(run.dir / "drone_0.log").find("dropped mission from drone -1: spoofed_id"),
            std::string::npos);
  for (const auto& p : s["processes"]) EXPECT_EQ(p.value("exit_code", -1), 0) << p.dump();
}

TEST(LaunchTest, SecuredRunCapturesWhileEveryImpostorFails) {
  // GIVEN the default scenario with security on and its PKI made beforehand (as for drones on
  // several machines), pursuer 0 started 8 s late, and impostors on the same domain from
  // before the start: without keys, one claiming pursuer 0 next to the evader (a fake
  // capture), one claiming the evader (a ghost), one waiting to abort the mission, one
  // flooding the readers with ids; with a foreign PKI's keys, one claiming pursuer 0; with
  // pursuer 2's own keys, one claiming the evader from its own partition
  constexpr int kDomain = 223;
  const fs::path base = FreshFolder("secured");
  const std::string make_pki = (RepoRoot() / "deploy/security/make-pki.sh").string();
  ASSERT_EQ(
      std::system(
          (make_pki + " --out " + (base / "pki").string() + " --drones 5 > /dev/null").c_str()),
      0);
  ASSERT_EQ(
      std::system(
          (make_pki + " --out " + (base / "foreign").string() + " --drones 5 > /dev/null").c_str()),
      0);
  const fs::path scenario = WriteScenario(base, "{0: 8.0}", "[]", 20.0, 4, 120, "security: on\n");
  Rogues rogues(base, scenario, kDomain);
  rogues.Start("fake_capture", {"--impersonate", "0"});
  rogues.Start("ghost_evader", {"--fake-evader"});
  rogues.Start("hijack", {"--mission", "abort"});
  rogues.Start("flood", {"--flood-instances", "--rate", "200"});
  rogues.Start("foreign",
               {"--impersonate", "0", "--pki", (base / "foreign").string(), "--as", "drone0"});
  rogues.Start("insider", {"--fake-evader", "--pki", (base / "pki").string(), "--as", "drone2",
                           "--partition", "drone2"});
  // WHEN the launcher runs it with that PKI
  const LaunchRun run = Launch("secured", kDomain, "{0: 8.0}", "[]", 20.0, 4, 120, "security: on\n",
                               {"--pki", (base / "pki").string()});
  rogues.Stop();
  // THEN the referee waited for the real pursuer 0 and the run captured safely, by a real
  // pursuer next to the real evader by the drones' own logs
  EXPECT_EQ(run.exit_code, 0);
  ExpectSafeCapture(run);
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  EXPECT_EQ(s["missing_at_start"], nlohmann::json::array()) << s["missing_at_start"].dump();
  const std::string events = ReadFile(run.dir / "events.csv");
  std::smatch ready;
  ASSERT_TRUE(std::regex_search(events, ready, std::regex("\\n([0-9.]+),drone_ready,0,")));
  EXPECT_GE(std::stod(ready[1].str()), 8.0) << "the referee heard a pursuer 0 before it started";
  const int by = s.value("captured_by", -1);
  ASSERT_GE(by, 0);
  const double t = s.value("capture_time_s", -1.0);
  const auto pursuer = LoggedPosition(run.dir / ("drone_" + std::to_string(by) + ".csv"), t);
  const auto evader = LoggedPosition(run.dir / "drone_4.csv", t);
  ASSERT_TRUE(pursuer && evader);
  EXPECT_LE((*pursuer - *evader).norm(), s.value("r_capture_m", 0.0) + 0.05);
  // AND no keyless or foreign impostor was ever heard (authentication refused them, logged at
  // the receivers), the insider's claim was refused as unauthorised, and nothing else was
  // refused: no other sample reached any receiver
  const auto& reasons = s["rejected_by_reason"];
  EXPECT_GT(reasons.value("unauthorised", 0), 0) << reasons.dump();
  EXPECT_EQ(s.value("rejected_messages", -1), reasons.value("unauthorised", 0)) << reasons.dump();
  for (const char* log : {"drone_1.log", "drone_4.log"}) {
    const std::string text = ReadFile(run.dir / log);
    EXPECT_NE(text.find("refused participant"), std::string::npos) << log;
    EXPECT_NE(text.find("unauthorised (writer"), std::string::npos) << log;
  }
  // AND the keyless hijacker never heard a mission status (it says so the moment it does)
  const std::string hijack = ReadFile(rogues.Log("hijack"));
  EXPECT_EQ(hijack.find("heard a mission status"), std::string::npos) << hijack;
  // AND each impostor ran to the end and said what it sent, the hijacker "nothing"; or Fast DDS
  // 2.9 aborted it on its lease-check assertion as the team left (README, Large swarms: a race
  // of Fast DDS's own; the likeliest reason the hijacker's summary was once missing in CI)
  ASSERT_EQ(rogues.Endings().size(), 6u);
  for (const auto& [name, code] : rogues.Endings()) {
    const std::string log = ReadFile(rogues.Log(name));
    const bool fast_dds_race = code == 128 + SIGABRT && log.find("PDP.cpp") != std::string::npos &&
                               log.find("Assertion") != std::string::npos;
    EXPECT_TRUE(code == 0 || fast_dds_race) << name << " ended " << code << ":\n" << log;
    if (name == "hijack" && code == 0) {
      EXPECT_NE(log.find("sent nothing (it never heard a started mission)"), std::string::npos)
          << log;
    }
  }
}

TEST(LaunchTest, KilledDroneIsNoticedWithinASecondAndTheRestCapture) {
  // GIVEN the default scenario with five pursuers, pursuer 4 killed (SIGKILL) 8 s after the
  // start. (Four survivors: three SPRR pursuers capture too, but in 3-D they enclose the
  // evader only against walls and obstacles, and at full fidelity took up to 120 s and more
  // in 4 of 20 simulated trials, so they would make this test a lottery.) The limit is 240 s:
  // what is tested is that the rest capture, and an MCP evader that slips out of a closing
  // ring (as one did at 55 s in a clean run) takes a while to corner again.
  // WHEN the launcher runs it
  const LaunchRun run = Launch("kill", 222, "{}", "[{at_s: 8.0, drone: 4, action: kill}]", 20.0,
                               /*pursuers=*/5, /*t_limit_s=*/240);
  // THEN every surviving drone noticed the loss within 1 s, the scheduled kill is no crash,
  // and the other four pursuers still capture safely
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  ExpectSafeCapture(run);
  ASSERT_EQ(s["faults"].size(), 1u);
  const auto& noticed = s["faults"][0]["noticed_by"];
  for (int id : {0, 1, 2, 3, 5}) {
    const std::string k = std::to_string(id);
    ASSERT_TRUE(noticed.contains(k) && noticed[k].is_number())
        << "drone " << id << " never noticed: " << s["faults"].dump();
    EXPECT_LE(noticed[k].get<double>(), 1.0) << "drone " << id;
  }
  EXPECT_EQ(run.exit_code, 0);
  for (const auto& p : s["processes"])
    if (p.value("name", "") == "drone_4") {
      EXPECT_TRUE(p.value("expected", false)) << p.dump();
    }
}

TEST(LaunchTest, FrozenDroneIsDroppedThenRejoinsWhenResumed) {
  // GIVEN the default scenario with pursuer 2 frozen (SIGSTOP) 6 s after the start and thawed
  // (SIGCONT) 3 s later, as a hung flight computer that recovers would be
  // WHEN the launcher runs it
  const LaunchRun run =
      Launch("freeze", 224, "{}",
             "[{at_s: 6.0, drone: 2, action: stop}, {at_s: 9.0, drone: 2, action: resume}]");
  // THEN every peer dropped the frozen drone within 1 s and took it back within 6 s of the
  // thaw (it rejoined the network as a new participant); the thawed drone knew it had been
  // away, and the run stayed safe with every process exiting 0. (Capture is the default run's
  // test: in a fresh-clone CI run the team closed to 0.47 m after the rejoin and then hovered
  // 0.5-1.0 m from the evader until the time limit, the real-time endgame stall the late-joiner
  // test describes; here it would only make a test of dropping and rejoining fail by chance.)
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  ExpectSafeRun(run);
  EXPECT_TRUE(s.value("phase", "") == "captured" || s.value("phase", "") == "timeout")
      << s.value("phase", "");
  EXPECT_TRUE(run.exit_code == 0 || run.exit_code == 1) << run.exit_code;
  ASSERT_EQ(s["faults"].size(), 2u) << s["faults"].dump();
  for (const auto& fault : s["faults"]) {
    const auto& noticed = fault["noticed_by"];
    for (int id : {0, 1, 3, 4}) {
      const std::string k = std::to_string(id);
      ASSERT_TRUE(noticed.contains(k) && noticed[k].is_number())
          << "drone " << id << " never noticed the " << fault.value("action", "?") << ": "
          << s["faults"].dump();
      // (A resumed drone of a secured run joins afresh: the peers dropped its participant
      // during the 3 s, and authenticating the new one took 2.5 s here, 4.2 s in a CI run.)
      const double limit_s = fault.value("action", "") == "resume" ? 6.0 : 1.0;
      EXPECT_LE(noticed[k].get<double>(), limit_s) << "drone " << id << ", " << fault.dump();
    }
  }
  ASSERT_TRUE(s["drones"].contains("2")) << "no record of the frozen drone: " << s.dump();
  EXPECT_NE(ReadFile(run.dir / "drone_2.log").find("rejoining the network"), std::string::npos);
  const auto& thawed = s["drones"]["2"];
  bool resumed = false;
  for (const auto& e : thawed["peer_events"]) resumed |= e.value("kind", "") == "resumed";
  EXPECT_TRUE(resumed) << thawed["peer_events"].dump();
  // (Samples that went stale while it slept: none with security, as the peers stop sending to
  // a participant they dropped; any that came are refused as stale, never used.)
  for (const auto& p : s["processes"]) EXPECT_EQ(p.value("exit_code", -1), 0) << p.dump();
}

TEST(LaunchTest, AFrozenEvaderDoesNotEndTheMission) {
  // GIVEN the default scenario with the evader frozen (SIGSTOP) 6 s after the start for 2 s
  const LaunchRun run =
      Launch("evader_freeze", 225, "{}",
             "[{at_s: 6.0, drone: 4, action: stop}, {at_s: 8.0, drone: 4, action: resume}]");
  // THEN the referee did not abort (the evader was back within peers.rejoin_s), every pursuer
  // noticed the freeze and the thaw, the run stayed safe, and every process exited 0 with the
  // verdict (the resumed evader too)
  ExpectSafeRun(run);
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  EXPECT_NE(s.value("phase", ""), "aborted") << s.value("reason", "");
  EXPECT_TRUE(run.exit_code == 0 || run.exit_code == 1) << run.exit_code;
  ASSERT_EQ(s["faults"].size(), 2u);
  for (const auto& fault : s["faults"])
    for (int id : {0, 1, 2, 3}) {
      const std::string k = std::to_string(id);
      EXPECT_TRUE(fault["noticed_by"][k].is_number())
          << "drone " << id << " never noticed the " << fault.value("action", "?") << ": "
          << fault.dump();
    }
  for (const auto& p : s["processes"]) {
    EXPECT_EQ(p.value("ending", ""), "clean") << p.dump();
  }
  EXPECT_TRUE(s["without_verdict"].empty()) << s["without_verdict"].dump();
}

TEST(LaunchTest, DronesWhoseClocksAreOffRefuseAtTheStartAndAreNeverInvisible) {
  // GIVEN pursuer 2 whose clock runs 100 ms ahead and pursuer 3 whose clock runs 100 ms behind
  // (an unsynchronised host each), a 10 s wait for drones (drone 2 is never counted ready, so
  // the referee waits all of it: 3 s was too short for the others to be ready on a loaded CI
  // machine, which then aborted with nobody ready) and a 30 s mission
  const LaunchRun run = Launch("clock", 226, "{}",
                               "[{at_s: 0, drone: 2, action: clock_offset, offset_ms: 100},"
                               " {at_s: 0, drone: 3, action: clock_offset, offset_ms: -100}]",
                               10.0, 4, 30);
  // THEN both refused to fly with one line saying by how much (exit 4, "refused", which is not
  // a crash), the drone whose stamps lay ahead was never counted ready, the others flew the
  // mission safely, and the launcher did not report a crash
  ExpectSafeRun(run);
  const auto& s = run.summary;
  ASSERT_TRUE(s.is_object());
  EXPECT_NE(run.exit_code, 3) << s["crashed_processes"].dump();
  for (const auto& [id, offset_s] :
       std::vector<std::pair<std::string, double>>{{"2", 0.1}, {"3", -0.1}}) {
    const auto& d = s["drones"][id];
    const std::string reason = d.value("exit_reason", "");
    const std::size_t at = reason.find("clock is ");
    ASSERT_NE(at, std::string::npos) << d.dump();
    // the measured offset: the injected one plus the network's delay (loopback: ~ms)
    EXPECT_NEAR(std::stod(reason.substr(at + 9)), offset_s, 0.02) << reason;
    EXPECT_EQ(d.value("replans", -1), 0) << d.dump();
  }
  for (const auto& p : s["processes"]) {
    const std::string name = p.value("name", "");
    const bool off = name == "drone_2" || name == "drone_3";
    EXPECT_EQ(p.value("ending", ""), off ? "refused" : "clean") << p.dump();
  }
  const auto missing = s["missing_at_start"];
  EXPECT_NE(std::find(missing.begin(), missing.end(), 2), missing.end()) << missing.dump();
  EXPECT_GT(s["rejected_by_reason"].value("future_stamp", 0), 0) << s["rejected_by_reason"].dump();
}

TEST(LaunchTest, BadScenarioFailsAtStartNamingTheKey) {
  // GIVEN a scenario whose r_safe_m is negative
  const fs::path dir = fs::path(::testing::TempDir()) / "sprr_launch_bad";
  fs::remove_all(dir);
  fs::path scenario = WriteScenario(dir, "{}", "[]");
  std::string text = ReadFile(scenario);
  text = std::regex_replace(text, std::regex("r_safe_m: 0\\.3"), "r_safe_m: -1");
  std::ofstream(scenario) << text;
  // WHEN the launcher and an agent are started on it
  const int launch = RunCommand({(test::BinDir() / "sprr_launch").string(), scenario.string(),
                                 "--out", (dir / "run").string(), "--domain", "223"},
                                dir / "launch.log");
  const int agent = RunCommand({(test::BinDir() / "sprr_agent").string(), "--id", "0", "--role",
                                "pursuer", "--scenario", scenario.string(), "--domain", "223"},
                               dir / "agent.log");
  // THEN both fail at once with exit code 2 and a message naming the file and the key
  EXPECT_EQ(launch, 2);
  EXPECT_EQ(agent, 2);
  for (const char* log : {"launch.log", "agent.log"}) {
    const std::string out = ReadFile(dir / log);
    EXPECT_NE(out.find("limits.r_safe_m"), std::string::npos) << out;
    EXPECT_NE(out.find(scenario.string()), std::string::npos) << out;
  }
}

TEST(LaunchTest, EveryToolAnswersABadCommandLineWithCodeTwoAndHelpWithZero) {
  // GIVEN each of the stack's tools with the options it requires (the scenario need not exist:
  // the command line is judged before any file is read)
  const fs::path dir = fs::path(::testing::TempDir()) / "sprr_cli";
  fs::create_directories(dir);
  const std::string scenario = (dir / "never_read.yaml").string();
  const std::vector<std::pair<std::string, std::vector<std::string>>> tools = {
      {"sprr_agent", {"--id", "0", "--role", "pursuer", "--scenario", scenario}},
      {"sprr_referee", {"--scenario", scenario}},
      {"sprr_rogue", {"--scenario", scenario}},
      {"sprr_launch", {scenario}},
      {"sprr_sim", {"--out", (dir / "sim").string()}},
  };
  for (const auto& [tool, required] : tools) {
    const std::string bin = (test::BinDir() / tool).string();
    const fs::path log = dir / (tool + ".log");
    // WHEN it is given an option it does not know
    std::vector<std::string> args = {bin};
    args.insert(args.end(), required.begin(), required.end());
    args.push_back("--no-such-option");
    const int unknown = RunCommand(args, log);
    const std::string said_unknown = ReadFile(log);
    // THEN it exits 2 naming the option
    EXPECT_EQ(unknown, 2) << tool << ": " << said_unknown;
    EXPECT_NE(said_unknown.find("--no-such-option"), std::string::npos)
        << tool << ": " << said_unknown;
    // WHEN a required option is missing THEN it exits 2 saying so and pointing at --help
    const int missing = RunCommand({bin}, log);
    const std::string said_missing = ReadFile(log);
    EXPECT_EQ(missing, 2) << tool << ": " << said_missing;
    EXPECT_NE(said_missing.find("is required"), std::string::npos) << tool << ": " << said_missing;
    EXPECT_NE(said_missing.find("--help"), std::string::npos) << tool << ": " << said_missing;
    // WHEN it is asked for --help THEN it exits 0 with a usage text
    EXPECT_EQ(RunCommand({bin, "--help"}, log), 0) << tool;
    EXPECT_NE(ReadFile(log).find("Usage"), std::string::npos) << tool;
  }
}

}  // namespace
}  // namespace sprr::agents
