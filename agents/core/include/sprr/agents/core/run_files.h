#pragma once
// The run folder's files (DESIGN.md section 8) as typed structs: their names, and the JSON
// reports with to_json / from_json. The drone and referee processes write them, the launcher's
// run summary reads them back; both sides use these definitions, so a key is spelt once.
//
// Reading is tolerant: a report written by a killed process may be cut off (then it does not
// parse at all: ReadReport says so), and a field that is absent or of the wrong type keeps its
// default and is recorded in `absent` so that the summary can say null instead of a number.

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "sprr/agents/core/validate.h"
#include "sprr/perception/world.h"

namespace sprr::agents {

// File names inside a run folder.
inline constexpr const char* kRefereeReportFile = "referee.json";
inline constexpr const char* kRefereeSeriesFile = "referee.csv";
/// referee.csv's columns.
inline constexpr const char* kRefereeSeriesHeader =
    "t_s,capture_distance_m,min_pursuer_separation_m,min_obstacle_clearance_m,evader_volume_m3,"
    "rejected_messages";
inline constexpr const char* kRefereeEventsFile = "events.csv";
inline constexpr const char* kMapPointsFile = "map_points.csv";
inline constexpr const char* kLaunchEventsFile = "launch_events.csv";
inline constexpr const char* kSummaryFile = "summary.json";
inline constexpr const char* kScenarioCopyFile = "scenario.yaml";
/// How outside programs join a run with team.external (sprr_launch writes it; launcher.h).
inline constexpr const char* kExternalFile = "external.json";
inline constexpr const char* kExternalMapFile = "map.pcd";  ///< the map, for outside programs
std::string DroneName(int id);                              ///< "drone_<K>"
std::string DroneReportFile(int id);                        ///< "drone_<K>.json"
std::string DroneStateFile(int id);                         ///< "drone_<K>.csv"
std::string DroneTimingFile(int id);                        ///< "drone_<K>_timing.csv"
std::string DroneLogFile(int id);                           ///< "drone_<K>.log"
std::string DroneReplayFile(int id);                        ///< "drone_<K>_replay.bin" (replay.h)

/// Dropped samples: the total and the count per reason (by ToString(Reject)).
struct RejectReport {
  std::uint64_t total = 0;
  std::map<std::string, std::uint64_t> by_reason;
  static RejectReport Of(const RejectCounters& counters);
};

/// A peer event of a drone's log, with the wall clock when it was written.
struct PeerEventRecord {
  std::string kind;  ///< peer_joined, peer_lost, peer_regained, resumed
  int id = 0;        ///< the peer (resumed: the drone itself)
  double t_s = 0.0;  ///< mission time
  std::int64_t wall_ns = 0;
  double age_s = 0.0;  ///< age of the peer's newest sample (resumed: how far behind)
};

/// drone_<K>.json: how a drone's process ended and what it counted.
/// One loop's deadlines over a flight: how often it ran, how often it ran too late, and how
/// late it started (ms after its due instant) at the 99th percentile and at worst.
struct DeadlineReport {
  std::uint64_t runs = 0;
  std::uint64_t missed = 0;
  double p99_late_ms = 0.0;
  double max_late_ms = 0.0;
  /// Mission time of each missed run, s, the first kMaxMissTimes of them: whether a miss was
  /// the drone's own or the whole machine's (every drone late at once) is told by comparing them.
  std::vector<double> missed_at_s;
};
inline constexpr std::size_t kMaxMissTimes = 512;

/// A drone's three loops (DeadlineMeter in mission_runner.h says what "missed" is).
struct DeadlineReports {
  DeadlineReport control;
  DeadlineReport state;
  DeadlineReport replan;
};

/// Where a drone's CPU went over its flight, % of a core, by thread: its control loop, and of
/// that its vehicle model's steps (the SUNDIALS model standing in for the hardware, which a real
/// drone does not pay); its planner; its exchange's send thread; its log writer; and the
/// middleware's own threads (Fast DDS's receive, event and discovery threads). Together they are
/// cpu_percent, less what a thread that ended during the flight ran.
struct CpuByThread {
  double control = 0.0;
  double vehicle_model = 0.0;  ///< part of control
  double planner = 0.0;
  double send = 0.0;
  double logs = 0.0;
  double middleware = 0.0;

  CpuByThread& operator+=(const CpuByThread& o) {
    control += o.control;
    vehicle_model += o.vehicle_model;
    planner += o.planner;
    send += o.send;
    logs += o.logs;
    middleware += o.middleware;
    return *this;
  }
  /// Every part times k (seconds into percent, a sum into a mean).
  CpuByThread operator*(double k) const {
    return {control * k, vehicle_model * k, planner * k, send * k, logs * k, middleware * k};
  }
};

struct DroneReport {
  int id = 0;
  std::string role;  ///< "pursuer" or "evader"
  bool joined_late = false;
  std::string exit_reason;
  double flight_s = 0.0;
  double cpu_s = 0.0;
  double cpu_percent = 0.0;
  /// Absent (null) when /proc could not list the threads, or the drone never flew.
  std::optional<CpuByThread> cpu_percent_by_thread;
  int control_priority = 0;  ///< SCHED_FIFO priority the control loop ran at, 0 normal
  int planner_priority = 0;  ///< SCHED_FIFO priority the planner thread ran at, 0 normal
  int send_priority = 0;     ///< SCHED_FIFO priority the exchange's send thread ran at, 0 normal
  int cpu = -1;              ///< the one CPU the process ran on (sprr_agent --cpu), -1 any
  /// The CPU latency bound (us) the process held while it flew (CpuLatencyRequest), -1 none.
  int cpu_latency_us = -1;
  double tick_phase = 0.0;  ///< where in the control period its ticks fell, a fraction
  int replans = 0;
  int unusable_regions = 0;
  int failed_plans = 0;
  int braking_plans = 0;
  int vehicle_faults = 0;
  double min_obstacle_clearance_m = 0.0;
  RejectReport rejected;
  /// Own samples never sent: a newer one of the topic took their place, or the middleware
  /// would not take them (Exchange::SupersededSends).
  std::uint64_t superseded_sends = 0;
  /// Writes of the flight's logs (state, timing, replay) that found their ring full and
  /// wrote to the file themselves: each a control tick that waited for the disk (LogFile).
  std::uint64_t log_waits = 0;
  DeadlineReports deadlines;
  std::vector<PeerEventRecord> peer_events;
  /// Keys that were absent or unreadable when read back (never written).
  std::set<std::string> absent;
  bool Has(const char* key) const { return absent.count(key) == 0; }
};

/// referee.json: the referee's verdict.
struct RefereeReport {
  std::string phase;  ///< ToString(MissionPhase)
  bool captured = false;
  double capture_time_s = 0.0;
  int captured_by = -1;
  std::optional<double> min_pursuer_separation_m;  ///< null when never measured
  std::optional<double> min_obstacle_clearance_m;
  std::optional<double> final_capture_distance_m;
  int separation_breaches = 0;
  int clearance_breaches = 0;
  std::vector<int> lost_drones;
  std::vector<int> missing_at_start;
  std::string reason;
  RejectReport rejected;
  double r_capture_m = 0.0;
  double r_safe_m = 0.0;
  double t_limit_s = 0.0;
  int num_pursuers = 0;
  std::vector<double> world_min_m;
  std::vector<double> world_max_m;
  std::int64_t epoch_ns = 0;
  std::set<std::string> absent;
  bool Has(const char* key) const { return absent.count(key) == 0; }
};

struct MissionConfig;  // mission_config.h
/// The mission's radii, limit, team size and Q into a report.
void SetMission(const MissionConfig& mission, RefereeReport* report);

void to_json(nlohmann::json& j, const RejectReport& r);
void to_json(nlohmann::json& j, const PeerEventRecord& e);
void to_json(nlohmann::json& j, const CpuByThread& c);
void to_json(nlohmann::json& j, const DroneReport& r);
void to_json(nlohmann::json& j, const RefereeReport& r);
/// Tolerant readers (see the file comment); false when j is not an object.
bool FromJson(const nlohmann::json& j, RejectReport* r);
/// False also when a part is missing.
bool FromJson(const nlohmann::json& j, CpuByThread* c);
bool FromJson(const nlohmann::json& j, DroneReport* r);
bool FromJson(const nlohmann::json& j, RefereeReport* r);

/// map_points.csv: the map for plots and replays, every k-th point so that at most
/// kMaxMapPointsLogged are written. Throws std::runtime_error naming the file.
inline constexpr std::size_t kMaxMapPointsLogged = 20000;
void WriteMapPoints(const std::string& path, const perception::PointCloud& points);

/// Writes a report as indented JSON; throws std::runtime_error naming the file on failure.
void WriteReport(const std::string& path, const nlohmann::json& report);
/// Whether a report file exists, and whether it parsed as a JSON object.
enum class ReportFile { kAbsent, kCutOff, kOk };
ReportFile ReadReport(const std::string& path, nlohmann::json* out);

}  // namespace sprr::agents
