#include "sprr/agents/launch/run_summary.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::int64_t kFaultWallNs = 1'700'000'000'000'000'000;
constexpr std::int64_t kMs = 1'000'000;
constexpr const char* kTimingHeader =
    "t_s,own_region_ms,evader_region_ms,strategy_ms,route_ms,front_end_ms,back_end_ms,"
    "replan_cycle_ms\n";

/// A fresh, empty folder under the system's temporary directory, removed at the end.
class TempRunDir {
 public:
  explicit TempRunDir(const std::string& tag)
      : path_(fs::temp_directory_path() /
              ("sprr_run_summary_" + tag + "_" + std::to_string(getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempRunDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }
  void Write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name, std::ios::binary) << text;
  }

 private:
  fs::path path_;
};

json ReadSummary(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return json::parse(in);
}

/// A timing row whose every stage is `stage_ms` and whose replan cycle is `cycle_ms`.
std::string TimingRow(double t_s, double stage_ms, double cycle_ms) {
  std::string row = std::to_string(t_s);
  for (int i = 0; i < 6; ++i) row += "," + std::to_string(stage_ms);
  return row + "," + std::to_string(cycle_ms) + "\n";
}

Scenario TwoPursuerScenario() {
  Scenario s;
  s.name = "unit";
  s.mission.num_pursuers = 2;  // drones 0, 1 pursue; drone 2 is the evader
  s.mission.r_capture_m = 0.4;
  s.mission.r_safe_m = 0.3;
  s.mission.t_limit_s = 90.0;
  return s;
}

ProcessOutcome Exited(const std::string& name, int drone, int code) {
  ProcessOutcome p;
  p.name = name;
  p.drone = drone;
  p.pid = 1000 + drone;
  p.exited = true;
  p.exit_code = code;
  return p;
}

ProcessOutcome Signalled(const std::string& name, int drone, int sig, bool expected) {
  ProcessOutcome p;
  p.name = name;
  p.drone = drone;
  p.pid = 1000 + drone;
  p.exited = false;
  p.signal = sig;
  p.expected = expected;
  return p;
}

/// The run folder of a 2-pursuer run in which the evader (drone 2) was SIGKILLed by the fault
/// schedule: its report is absent and its timing CSV ends in a cut-off line.
/// A drone report's deadlines: every loop alike.
json Deadlines(int runs, int missed, double p99_ms, double max_ms) {
  const json loop = {
      {"runs", runs}, {"missed", missed}, {"p99_late_ms", p99_ms}, {"max_late_ms", max_ms}};
  return {{"control", loop}, {"state", loop}, {"replan", loop}};
}

class RunSummaryTest : public ::testing::Test {
 protected:
  RunSummaryTest() : dir_("full") {
    dir_.Write("referee.json", json{{"phase", "captured"},
                                    {"captured", true},
                                    {"capture_time_s", 42.5},
                                    {"captured_by", 1},
                                    {"min_pursuer_separation_m", 0.55},
                                    {"min_obstacle_clearance_m", 0.5},
                                    {"final_capture_distance_m", 0.38},
                                    {"separation_breaches", 1},
                                    {"clearance_breaches", 0},
                                    {"lost_drones", json::array({2})},
                                    {"missing_at_start", json::array()},
                                    {"reason", "pursuer 1 within r_c"},
                                    {"rejected_messages", 3},
                                    {"rejected_by_reason", {{"nan", 2}, {"stale", 1}}},
                                    {"epoch_ns", kFaultWallNs - 30'000 * kMs}}
                                   .dump());
    json peer_events_0 = json::array({
        // Before the fault: an earlier loss of the same drone does not count.
        {{"kind", "peer_lost"}, {"id", 2}, {"t_s", 1.0}, {"wall_ns", kFaultWallNs - 5000 * kMs}},
        // After the fault but about another drone.
        {{"kind", "peer_lost"}, {"id", 1}, {"t_s", 30.2}, {"wall_ns", kFaultWallNs + 200 * kMs}},
        {{"kind", "peer_lost"}, {"id", 2}, {"t_s", 30.7}, {"wall_ns", kFaultWallNs + 700 * kMs}},
    });
    dir_.Write("drone_0.json", json{{"id", 0},
                                    {"role", "pursuer"},
                                    {"exit_reason", "mission_over"},
                                    {"cpu_percent", 20.0},
                                    {"control_priority", 20},
                                    {"planner_priority", 1},
                                    {"cpu", 0},
                                    {"deadlines", Deadlines(5000, 0, 0.2, 1.0)},
                                    {"log_waits", 2},
                                    {"replans", 10},
                                    {"min_obstacle_clearance_m", 0.45},
                                    {"rejected_messages", 1},
                                    {"rejected_by_reason", {{"nan", 1}}},
                                    {"peer_events", peer_events_0}}
                                   .dump());
    json peer_events_1 = json::array({{{"kind", "peer_lost"},
                                       {"id", 2},
                                       {"t_s", 31.25},
                                       {"wall_ns", kFaultWallNs + 1250 * kMs}}});
    dir_.Write("drone_1.json", json{{"id", 1},
                                    {"role", "pursuer"},
                                    {"exit_reason", "mission_over"},
                                    {"cpu_percent", 30.0},
                                    {"control_priority", 20},
                                    {"planner_priority", 0},
                                    {"cpu", -1},
                                    {"deadlines", Deadlines(4000, 3, 0.4, 27.0)},
                                    {"log_waits", 5},
                                    {"replans", 10},
                                    {"min_obstacle_clearance_m", 0.35},
                                    {"rejected_messages", 2},
                                    {"rejected_by_reason", {{"stale", 2}}},
                                    {"peer_events", peer_events_1}}
                                   .dump());
    // Drone 0: replan cycles 10, 9, ..., 1 ms (unsorted on purpose); drone 1: 11..20 ms.
    std::string timing_0 = kTimingHeader;
    for (int i = 10; i >= 1; --i) timing_0 += TimingRow(0.1 * i, 0.5, i);
    dir_.Write("drone_0_timing.csv", timing_0);
    std::string timing_1 = kTimingHeader;
    for (int i = 11; i <= 20; ++i) timing_1 += TimingRow(0.1 * i, 0.5, i);
    dir_.Write("drone_1_timing.csv", timing_1);
    // Drone 2: two complete rows (100 and 200 ms), then a line cut off by the SIGKILL.
    dir_.Write("drone_2_timing.csv", std::string(kTimingHeader) + TimingRow(0.1, 0.5, 100) +
                                         TimingRow(0.2, 0.5, 200) + "0.3,0.5,0.5,0.");

    outcomes_ = {Exited("referee", -1, 0), Exited("drone_0", 0, 0), Exited("drone_1", 1, 1),
                 Signalled("drone_2", 2, SIGKILL, /*expected=*/true)};
    faults_ = {{kFaultWallNs, 2, "kill"}};
  }

  RunSummaryView Write() {
    return WriteRunSummary(dir_.path().string(), TwoPursuerScenario(), 17, outcomes_, faults_);
  }

  TempRunDir dir_;
  std::vector<ProcessOutcome> outcomes_;
  std::vector<FaultRecord> faults_;
};

TEST(NearestRankPercentileTest, PicksTheSampleOfRankCeilPN) {
  // GIVEN the sorted samples 1..10
  const std::vector<double> samples = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  // WHEN percentiles are taken THEN each is the sample of rank ceil(p/100 * N), never an
  // interpolation between samples
  EXPECT_EQ(NearestRankPercentile(samples, 50.0), 5.0);
  EXPECT_EQ(NearestRankPercentile(samples, 51.0), 6.0);
  EXPECT_EQ(NearestRankPercentile(samples, 99.0), 10.0);
  EXPECT_EQ(NearestRankPercentile(samples, 100.0), 10.0);
  EXPECT_EQ(NearestRankPercentile(samples, 10.0), 1.0);
  EXPECT_EQ(NearestRankPercentile({7.0}, 50.0), 7.0);
  EXPECT_TRUE(std::isnan(NearestRankPercentile({}, 50.0)));
}

TEST(IsCrashTest, OnlyScheduledKillsAndCleanExitsAreNotCrashes) {
  // GIVEN how processes can end  THEN a clean exit and a scheduled kill are fine, a non-zero
  // exit, an unscheduled signal and the launcher's shutdown SIGTERM/SIGKILL (a hang) are crashes
  EXPECT_FALSE(IsCrash(Exited("drone_0", 0, 0)));
  EXPECT_FALSE(IsCrash(Signalled("drone_0", 0, SIGKILL, true)));
  EXPECT_TRUE(IsCrash(Exited("drone_0", 0, 2)));
  EXPECT_TRUE(IsCrash(Signalled("drone_0", 0, SIGSEGV, false)));
  EXPECT_TRUE(IsCrash(Signalled("drone_0", 0, SIGTERM, false)));
  EXPECT_TRUE(IsCrash(Signalled("drone_0", 0, SIGKILL, false)));
}

TEST_F(RunSummaryTest, CarriesTheRefereesVerdictAndTheScenario) {
  // GIVEN a captured run  WHEN the summary is written
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN the referee's verdict and the scenario's radii are in it
  EXPECT_EQ(s["scenario"], "unit");
  EXPECT_EQ(s["run_dir"], dir_.path().string());
  EXPECT_EQ(s["domain_id"], 17);
  EXPECT_EQ(s["phase"], "captured");
  EXPECT_EQ(s["reason"], "pursuer 1 within r_c");
  EXPECT_EQ(s["captured"], true);
  EXPECT_DOUBLE_EQ(s["capture_time_s"].get<double>(), 42.5);
  EXPECT_EQ(s["captured_by"], 1);
  EXPECT_DOUBLE_EQ(s["min_pursuer_separation_m"].get<double>(), 0.55);
  EXPECT_DOUBLE_EQ(s["r_capture_m"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(s["r_safe_m"].get<double>(), 0.3);
  EXPECT_EQ(s["num_pursuers"], 2);
  EXPECT_DOUBLE_EQ(s["t_limit_s"].get<double>(), 90.0);
  EXPECT_EQ(s["world"]["max_m"].size(), 3u);
  EXPECT_EQ(s["lost_drones"], json::array({2}));
  EXPECT_EQ(s["drones"]["0"]["exit_reason"], "mission_over");
  EXPECT_TRUE(s["drones"]["2"].is_null());
  EXPECT_TRUE(view.captured);
  EXPECT_DOUBLE_EQ(view.capture_time_s, 42.5);
  EXPECT_EQ(view.phase, "captured");
}

TEST_F(RunSummaryTest, SafetyUsesTheWorstOfRefereeAndDrones) {
  // GIVEN a referee separation of 0.55 m (< 2 r_s = 0.6 m) and clearances 0.5 (referee),
  // 0.45 and 0.35 m (drones)  WHEN the summary is written
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN the clearance is the smallest of all and each is judged against its bound
  EXPECT_DOUBLE_EQ(s["min_obstacle_clearance_m"].get<double>(), 0.35);
  EXPECT_EQ(s["safety"]["separation_ok"], false);
  EXPECT_EQ(s["safety"]["clearance_ok"], true);
  EXPECT_EQ(s["safety"]["separation_breaches"], 1);
  EXPECT_EQ(s["safety"]["clearance_breaches"], 0);
  EXPECT_FALSE(view.separation_ok);
  EXPECT_TRUE(view.clearance_ok);
  EXPECT_DOUBLE_EQ(view.min_obstacle_clearance_m, 0.35);
}

TEST_F(RunSummaryTest, SumsRejectedMessagesOverEveryProcess) {
  // GIVEN 3 rejects at the referee (2 nan, 1 stale), 1 at drone 0 (nan), 2 at drone 1 (stale)
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN the totals add up, by reason too
  EXPECT_EQ(s["rejected_messages"], 6);
  EXPECT_EQ(s["rejected_by_reason"]["nan"], 3);
  EXPECT_EQ(s["rejected_by_reason"]["stale"], 3);
  EXPECT_EQ(s["rejected_by_process"]["referee"], 3);
  EXPECT_EQ(view.rejected_messages, 6u);
}

TEST_F(RunSummaryTest, CrashedListHoldsNonZeroExitsButNotScheduledKills) {
  // GIVEN drone 1 exited with code 1 and drone 2 was SIGKILLed by the fault schedule
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN only drone 1 crashed, and every process is listed with how it ended
  ASSERT_EQ(s["crashed_processes"].size(), 1u);
  EXPECT_EQ(s["crashed_processes"][0]["name"], "drone_1");
  EXPECT_EQ(s["crashed_processes"][0]["exit_code"], 1);
  EXPECT_TRUE(s["crashed_processes"][0]["signal"].is_null());
  EXPECT_EQ(view.crashed_processes, 1);
  ASSERT_EQ(s["processes"].size(), 4u);
  EXPECT_EQ(s["processes"][3]["name"], "drone_2");
  EXPECT_EQ(s["processes"][3]["signal"], SIGKILL);
  EXPECT_EQ(s["processes"][3]["crashed"], false);
}

TEST_F(RunSummaryTest, TimingPercentilesAreNearestRankOverCompleteRows) {
  // GIVEN replan cycles 1..10 ms (drone 0), 11..20 ms (drone 1) and, in a cut-off file, 100 and
  // 200 ms (drone 2)  WHEN the summary is written
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN per drone and over all 22 samples together, p50 and p99 are the samples of rank
  // ceil(0.5 N) and ceil(0.99 N); the cut-off line is not a sample
  const json& by_drone = s["timing_ms_by_drone"];
  EXPECT_EQ(by_drone["0"]["replan_cycle"]["p50"], 5.0);
  EXPECT_EQ(by_drone["0"]["replan_cycle"]["p99"], 10.0);
  EXPECT_EQ(by_drone["0"]["replan_cycle"]["max"], 10.0);
  EXPECT_EQ(by_drone["0"]["replan_cycle"]["count"], 10);
  EXPECT_EQ(by_drone["2"]["replan_cycle"]["count"], 2);
  EXPECT_EQ(by_drone["2"]["own_region"]["count"], 2);
  const json& all = s["timing_ms"]["replan_cycle"];
  EXPECT_EQ(all["count"], 22);
  EXPECT_EQ(all["p50"], 11.0);
  EXPECT_EQ(all["p99"], 200.0);
  EXPECT_EQ(all["max"], 200.0);
  for (const char* stage :
       {"own_region", "evader_region", "strategy", "route", "front_end", "back_end"}) {
    EXPECT_EQ(s["timing_ms"][stage]["count"], 22) << stage;
    EXPECT_EQ(s["timing_ms"][stage]["p50"], 0.5) << stage;
  }
  EXPECT_EQ(view.replan_p50_ms, 11.0);
  EXPECT_EQ(view.replan_p99_ms, 200.0);
}

TEST_F(RunSummaryTest, MissedDeadlinesAreSummedAndTheWorstLatenessKept) {
  // GIVEN drone 0 without a missed deadline and drone 1 with 3 missed control ticks
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN the run counts every drone's runs and misses, and keeps the worst lateness
  EXPECT_EQ(s["deadlines"]["control"]["runs"], 9000);
  EXPECT_EQ(s["deadlines"]["control"]["missed"], 3);
  EXPECT_DOUBLE_EQ(s["deadlines"]["control"]["p99_late_ms_max"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(s["deadlines"]["control"]["max_late_ms"].get<double>(), 27.0);
  EXPECT_EQ(s["deadlines"]["replan"]["missed"], 3);
  EXPECT_EQ(s["deadlines_by_drone"]["1"]["control"]["missed"], 3);
  EXPECT_FALSE(s["deadlines_by_drone"].contains("2"));
  EXPECT_EQ(view.missed_control, 3u);
  EXPECT_DOUBLE_EQ(view.control_p99_late_ms, 0.4);
}

TEST_F(RunSummaryTest, MissesThatAQuarterOfTheTeamSharesAreCountedApart) {
  // GIVEN three drones (the evader's report there too): drones 0 and 1 both late at t = 5 s,
  // 10 ms apart (a stall of the machine), drone 0 alone again at t = 7 s, drone 2 never
  const auto report = [&](int id, const json& missed_at) {
    json deadlines = Deadlines(1000, static_cast<int>(missed_at.size()), 0.2, 9.0);
    deadlines["control"]["missed_at_s"] = missed_at;
    dir_.Write("drone_" + std::to_string(id) + ".json",
               json{{"id", id}, {"deadlines", deadlines}}.dump());
  };
  report(0, {5.000, 7.000});
  report(1, {5.010});
  report(2, json::array());
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN of the 3 misses (all timed), the 2 at t = 5 s came with another drone's: shared
  EXPECT_EQ(s["deadlines"]["control"]["missed"], 3);
  EXPECT_EQ(s["deadlines"]["control"]["missed_timed"], 3);
  EXPECT_EQ(s["deadlines"]["control"]["missed_together"], 2);
  EXPECT_EQ(view.missed_control_together, 2u);
  // AND with the times 100 ms apart none did
  report(1, {5.100});
  Write();
  EXPECT_EQ(ReadSummary(dir_.path())["deadlines"]["control"]["missed_together"], 0);
}

TEST_F(RunSummaryTest, LogWritesThatWaitedForTheDiskAreSummedOverTheDrones) {
  // GIVEN drones 0 and 1 whose control loops waited for the disk 2 and 5 times, drone 2 silent
  const RunSummaryView view = Write();
  // THEN the run counts 7
  EXPECT_EQ(ReadSummary(dir_.path())["log_waits"], 7);
  EXPECT_EQ(view.log_waits, 7u);
}

TEST_F(RunSummaryTest, CpuIsAveragedOverTheDronesThatReported) {
  // GIVEN 20 % and 30 % from drones 0 and 1, and no report from drone 2
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  EXPECT_DOUBLE_EQ(s["cpu_percent"]["mean"].get<double>(), 25.0);
  EXPECT_DOUBLE_EQ(s["cpu_percent"]["max"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(s["cpu_percent"]["by_drone"]["1"].get<double>(), 30.0);
  EXPECT_FALSE(s["cpu_percent"]["by_drone"].contains("2"));
  EXPECT_DOUBLE_EQ(view.mean_cpu_percent, 25.0);
  ASSERT_EQ(view.cpu_percent_by_drone.size(), 3u);
  EXPECT_TRUE(std::isnan(view.cpu_percent_by_drone[2]));
}

TEST_F(RunSummaryTest, CountsTheDronesWhoseLoopsRanRealTime) {
  // GIVEN drones 0 and 1 with real-time control loops, only drone 0 with a real-time planner
  // thread and pinned to a CPU, and no report from drone 2
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  EXPECT_EQ(s["realtime_control_drones"].get<int>(), 2);
  EXPECT_EQ(s["realtime_planner_drones"].get<int>(), 1);
  EXPECT_EQ(view.realtime_drones, 2);
  EXPECT_EQ(view.realtime_planner_drones, 1);
  EXPECT_EQ(s["pinned_drones"].get<int>(), 1);
  EXPECT_EQ(view.pinned_drones, 1);
  EXPECT_EQ(s["tick_phases"].get<int>(), 1);
  // AND with drone 1 pinned too, on its own phase, then on drone 0's (a tick group)
  for (const double phase : {0.5, 0.0}) {
    dir_.Write("drone_1.json", json{{"id", 1}, {"cpu", 1}, {"tick_phase", phase}}.dump());
    const RunSummaryView pinned = Write();
    EXPECT_EQ(pinned.pinned_drones, 2) << phase;
    EXPECT_EQ(ReadSummary(dir_.path())["tick_phases"].get<int>(), phase > 0 ? 2 : 1) << phase;
  }
}

TEST_F(RunSummaryTest, CpuByThreadIsAveragedOverTheDronesThatSplitIt) {
  // GIVEN drones without a split (reports of older runs)
  RunSummaryView view = Write();
  json s = ReadSummary(dir_.path());
  // THEN the summary has none
  EXPECT_TRUE(s["cpu_percent"]["by_thread"].is_null());
  EXPECT_TRUE(s["cpu_percent"]["mean_without_vehicle_model"].is_null());
  EXPECT_EQ(view.cpu_by_thread_drones, 0);
  // AND with drones 0 and 1 splitting theirs, and drone 2's split missing a part, the means
  // are over 0 and 1
  const auto with_split = [](int id, double k) {
    return json{{"id", id},
                {"cpu_percent", 10.0 * k},
                {"cpu_percent_by_thread",
                 {{"control", 1.0 * k},
                  {"vehicle_model", 0.25 * k},
                  {"planner", 2.0 * k},
                  {"send", 3.0 * k},
                  {"logs", 0.5 * k},
                  {"middleware", 3.5 * k}}}};
  };
  dir_.Write("drone_0.json", with_split(0, 1.0).dump());
  dir_.Write("drone_1.json", with_split(1, 3.0).dump());
  json partial = with_split(2, 100.0);
  partial["cpu_percent_by_thread"].erase("send");
  dir_.Write("drone_2.json", partial.dump());
  view = Write();
  s = ReadSummary(dir_.path());
  EXPECT_EQ(view.cpu_by_thread_drones, 2);
  const json& m = s["cpu_percent"]["by_thread"];
  EXPECT_DOUBLE_EQ(m["control"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(m["vehicle_model"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(m["planner"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(m["send"].get<double>(), 6.0);
  EXPECT_DOUBLE_EQ(m["logs"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(m["middleware"].get<double>(), 7.0);
  EXPECT_DOUBLE_EQ(view.mean_cpu_by_thread.middleware, 7.0);
  // AND without the simulated vehicle the drones took (10 - 0.25 + 30 - 0.75) / 2 %
  EXPECT_DOUBLE_EQ(s["cpu_percent"]["mean_without_vehicle_model"].get<double>(), 19.5);
  EXPECT_DOUBLE_EQ(view.mean_cpu_without_vehicle_percent, 19.5);
}

TEST_F(RunSummaryTest, CountsTheDronesThatBoundedTheirCoresIdleWakeUps) {
  // GIVEN drones whose reports say no CPU latency bound, or none at all
  RunSummaryView view = Write();
  json s = ReadSummary(dir_.path());
  // THEN none held one, and its bound is null
  EXPECT_EQ(s["cpu_latency"]["drones"].get<int>(), 0);
  EXPECT_TRUE(s["cpu_latency"]["us"].is_null());
  EXPECT_EQ(view.latency_bound_drones, 0);
  // AND with drone 0 holding 10 us and drone 1 0 us (the poll), both count and the lowest holds
  dir_.Write("drone_0.json", json{{"id", 0}, {"cpu_latency_us", 10}}.dump());
  dir_.Write("drone_1.json", json{{"id", 1}, {"cpu_latency_us", 0}}.dump());
  view = Write();
  s = ReadSummary(dir_.path());
  EXPECT_EQ(s["cpu_latency"]["drones"].get<int>(), 2);
  EXPECT_EQ(s["cpu_latency"]["us"].get<int>(), 0);
  EXPECT_EQ(view.latency_bound_drones, 2);
  EXPECT_EQ(view.cpu_latency_us, 0);
  // AND one saying -1 (it could not hold one) does not count
  dir_.Write("drone_1.json", json{{"id", 1}, {"cpu_latency_us", -1}}.dump());
  view = Write();
  EXPECT_EQ(view.latency_bound_drones, 1);
  EXPECT_EQ(view.cpu_latency_us, 10);
}

TEST_F(RunSummaryTest, NoticedByIsTheDelayToEachDronesFirstPeerLostAfterTheFault) {
  // GIVEN drone 2 killed at F; drone 0 saw it lost at F + 0.7 s (and once before F, and another
  // drone at F + 0.2 s), drone 1 at F + 1.25 s
  Write();
  const json s = ReadSummary(dir_.path());
  ASSERT_EQ(s["faults"].size(), 1u);
  const json& fault = s["faults"][0];
  EXPECT_EQ(fault["wall_ns"], kFaultWallNs);
  EXPECT_EQ(fault["drone"], 2);
  EXPECT_EQ(fault["action"], "kill");
  // THEN the delays are measured from the fault to the first loss of drone 2 after it
  EXPECT_NEAR(fault["noticed_by"]["0"].get<double>(), 0.7, 1e-9);
  EXPECT_NEAR(fault["noticed_by"]["1"].get<double>(), 1.25, 1e-9);
  EXPECT_FALSE(fault["noticed_by"].contains("2"));
}

TEST_F(RunSummaryTest, ANetworkFaultIsNoticedThroughTheDronesAcrossIt) {
  // GIVEN a partition of the host running drone 2 (drone 0 also lost drone 1, on its own side,
  // 200 ms after it: a loss that is not across the partition)
  FaultRecord partition;
  partition.wall_ns = kFaultWallNs;
  partition.drone = FaultRecord::kNetworkFault;
  partition.action = "partition";
  partition.hosts = {"far"};
  partition.side = {2};
  partition.detail = "partition: far | ground";
  faults_ = {partition};
  Write();
  const json fault = ReadSummary(dir_.path())["faults"][0];
  // THEN each drone's notice is its first loss of a drone on the far side, and the record says
  // which hosts and drones the fault was about
  EXPECT_TRUE(fault["drone"].is_null());
  EXPECT_EQ(fault["hosts"], json::array({"far"}));
  EXPECT_EQ(fault["drones_on_hosts"], json::array({2}));
  EXPECT_NEAR(fault["noticed_by"]["0"].get<double>(), 0.7, 1e-9);
  EXPECT_NEAR(fault["noticed_by"]["1"].get<double>(), 1.25, 1e-9);
}

TEST_F(RunSummaryTest, AServerFaultListsThePeersEachDroneLostAfterItAndNoNotice) {
  // GIVEN the discovery server killed at F (drones 0 and 1 logged losses after it)
  faults_ = {{kFaultWallNs, kDiscoveryMember, "kill"}};
  Write();
  const json fault = ReadSummary(dir_.path())["faults"][0];
  // THEN it is the server's, nobody is to notice it, and each drone's losses after it are
  // listed from its own report (drone 2 wrote none)
  EXPECT_TRUE(fault["drone"].is_null());
  EXPECT_EQ(fault["process"], "discovery");
  EXPECT_TRUE(fault["noticed_by"].empty());
  EXPECT_EQ(fault["peers_lost_after"]["0"], json::array({1, 2}));
  EXPECT_EQ(fault["peers_lost_after"]["1"], json::array({2}));
  EXPECT_FALSE(fault["peers_lost_after"].contains("2"));
  // AND a second server's fault is named as that server
  faults_ = {{kFaultWallNs, DiscoveryMember(1), "stop"}};
  Write();
  const json second = ReadSummary(dir_.path())["faults"][0];
  EXPECT_EQ(second["process"], "discovery2");
  EXPECT_TRUE(second["drone"].is_null());
  EXPECT_TRUE(second["noticed_by"].empty());
}

TEST_F(RunSummaryTest, AbsentAndCutOffFilesAreListed) {
  // GIVEN drone 2 left no report and a cut-off timing file
  const RunSummaryView view = Write();
  const json s = ReadSummary(dir_.path());
  // THEN the report is missing; the timing file is truncated, not missing (its rows count)
  EXPECT_EQ(s["missing_files"], json::array({"drone_2.json"}));
  EXPECT_EQ(s["truncated_files"], json::array({"drone_2_timing.csv"}));
  EXPECT_EQ(view.missing_files, std::vector<std::string>{"drone_2.json"});
}

TEST(RunSummaryEmptyTest, AnEmptyRunFolderGivesNullsNotACrash) {
  // GIVEN a run folder where every process died before writing anything, and a referee.json
  // cut off in the middle
  TempRunDir dir("empty");
  dir.Write("referee.json", R"({"phase": "captured", "captured": tr)");
  const std::vector<ProcessOutcome> outcomes = {Signalled("referee", -1, SIGSEGV, false)};
  // WHEN the summary is written
  RunSummaryView view;
  ASSERT_NO_THROW(view = WriteRunSummary(dir.path().string(), TwoPursuerScenario(), 3, outcomes,
                                         {{kFaultWallNs, 0, "stop"}}));
  const json s = ReadSummary(dir.path());
  // THEN the run is not captured, the values nobody wrote are null, every file is listed
  EXPECT_EQ(s["captured"], false);
  EXPECT_TRUE(s["phase"].is_null());
  EXPECT_TRUE(s["capture_time_s"].is_null());
  EXPECT_TRUE(s["min_pursuer_separation_m"].is_null());
  EXPECT_TRUE(s["min_obstacle_clearance_m"].is_null());
  EXPECT_TRUE(s["safety"]["separation_ok"].is_null());
  EXPECT_TRUE(s["timing_ms"].empty());
  EXPECT_EQ(s["rejected_messages"], 0);
  EXPECT_EQ(s["missing_files"].size(), 7u);  // referee.json + 3 reports + 3 timing files
  EXPECT_EQ(s["truncated_files"], json::array({"referee.json"}));
  EXPECT_TRUE(s["faults"][0]["noticed_by"].empty());
  ASSERT_EQ(s["crashed_processes"].size(), 1u);
  EXPECT_EQ(s["crashed_processes"][0]["signal"], SIGSEGV);
  EXPECT_TRUE(s["crashed_processes"][0]["exit_code"].is_null());
  EXPECT_FALSE(view.captured);
  EXPECT_TRUE(std::isnan(view.replan_p50_ms));
  EXPECT_TRUE(std::isnan(view.mean_cpu_percent));
}

}  // namespace
}  // namespace sprr::agents
