#include "sprr/agents/launch/run_summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "sprr/agents/core/clock.h"
#include "sprr/agents/core/judge.h"
#include "sprr/agents/core/mission_runner.h"
#include "sprr/agents/core/percentile.h"
#include "sprr/agents/core/run_files.h"

namespace sprr::agents {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Misses this close in mission time are one event (a stall of tens of ms makes each drone late
// for that long; the drones' ticks lie within 2 ms of each other).
constexpr double kTogetherS = 0.05;

/// The misses (mission times, one list per drone that reported its deadlines) that came with
/// misses of at least a quarter of the other drones (one at least) within kTogetherS: a cause
/// they share (the machine carrying them stalling, or overloaded; on two cores one core's stall
/// makes about half the team late), not one drone's own. None below 3 drones.
std::uint64_t MissedTogether(std::vector<std::vector<double>> times) {
  const std::size_t n = times.size();
  if (n < 3) return 0;
  for (std::vector<double>& v : times) std::sort(v.begin(), v.end());
  const std::size_t need = std::max<std::size_t>(1, (n - 1 + 3) / 4);  // a quarter, rounded up
  std::uint64_t together = 0;
  for (std::size_t k = 0; k < n; ++k) {
    for (const double t : times[k]) {
      std::size_t others = 0;
      for (std::size_t j = 0; j < n; ++j) {
        const std::vector<double>& v = times[j];
        const auto near = std::lower_bound(v.begin(), v.end(), t - kTogetherS);
        others += j != k && near != v.end() && *near <= t + kTogetherS;
      }
      together += others >= need;
    }
  }
  return together;
}

constexpr const char* kMsSuffix = "_ms";

/// A file read from the run folder: absent, present but unusable, or parsed.
enum class FileState { kAbsent, kTruncated, kOk };

FileState StateOf(ReportFile f) {
  switch (f) {
    case ReportFile::kAbsent:
      return FileState::kAbsent;
    case ReportFile::kCutOff:
      return FileState::kTruncated;
    case ReportFile::kOk:
      return FileState::kOk;
  }
  return FileState::kAbsent;
}

/// One stage's samples, by column name without the _ms suffix.
using StageSamples = std::map<std::string, std::vector<double>>;

struct TimingFile {
  FileState state = FileState::kAbsent;
  StageSamples stages;
};

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

std::optional<double> ParseNumber(const std::string& text) {
  if (text.empty()) return std::nullopt;
  try {
    std::size_t used = 0;
    const double value = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(value)) return std::nullopt;
    return value;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

/// Reads a timing CSV: a header row, then rows of numbers. A row is used only if it ends with a
/// newline and has as many fields as the header (a killed writer leaves its last line cut off);
/// within a used row, a field that is not a finite number is skipped for its column alone.
TimingFile ReadTimingCsv(const fs::path& path) {
  TimingFile file;
  std::ifstream in(path, std::ios::binary);
  if (!in) return file;
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();

  std::vector<std::string> lines;
  std::size_t start = 0;
  bool cut = false;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    if (end == std::string::npos) {
      cut = true;  // the last line lacks its newline: dropped
      break;
    }
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
    start = end + 1;
  }
  if (lines.empty()) {
    file.state = FileState::kTruncated;
    return file;
  }
  const std::vector<std::string> header = SplitCsv(lines.front());
  std::vector<std::string> stage_of_column(header.size());
  for (std::size_t c = 0; c < header.size(); ++c) {
    const std::string& name = header[c];
    const std::size_t suffix = std::char_traits<char>::length(kMsSuffix);
    if (name.size() > suffix && name.compare(name.size() - suffix, suffix, kMsSuffix) == 0) {
      stage_of_column[c] = name.substr(0, name.size() - suffix);
      file.stages[stage_of_column[c]];  // a stage with no rows still appears, count 0
    }
  }
  bool bad_row = false;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    const std::vector<std::string> fields = SplitCsv(lines[i]);
    if (fields.size() != header.size()) {
      bad_row = true;
      continue;
    }
    for (std::size_t c = 0; c < fields.size(); ++c) {
      if (stage_of_column[c].empty()) continue;
      if (const auto value = ParseNumber(fields[c]))
        file.stages[stage_of_column[c]].push_back(*value);
    }
  }
  file.state = (cut || bad_row) ? FileState::kTruncated : FileState::kOk;
  return file;
}

json OrNull(std::optional<double> value) { return value ? json(*value) : json(nullptr); }
json OrNull(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

json StageStats(std::vector<double> samples) {
  std::sort(samples.begin(), samples.end());
  json stats;
  stats["p50"] = OrNull(NearestRankPercentile(samples, 50.0));
  stats["p99"] = OrNull(NearestRankPercentile(samples, 99.0));
  stats["max"] = samples.empty() ? json(nullptr) : json(samples.back());
  stats["count"] = samples.size();
  return stats;
}

/// A report's reject counts added into by_reason; returns its total.
std::uint64_t AddRejects(const RejectReport& r, json& by_reason) {
  for (const auto& [reason, count] : r.by_reason) {
    const std::uint64_t previous =
        by_reason.contains(reason) ? by_reason[reason].get<std::uint64_t>() : 0;
    by_reason[reason] = previous + count;
  }
  return r.total;
}

json ProcessJson(const ProcessOutcome& p) {
  json out;
  out["name"] = p.name;
  out["drone"] = p.drone >= 0 ? json(p.drone) : json(nullptr);
  out["pid"] = p.pid;
  out["exited"] = p.exited;
  out["exit_code"] = p.exited ? json(p.exit_code) : json(nullptr);
  out["signal"] = p.exited ? json(nullptr) : json(p.signal);
  out["expected"] = p.expected;
  out["ending"] = ToString(EndingOf(p));
  out["crashed"] = IsCrash(p);
  return out;
}

/// Seconds from a fault to a drone's first event of the given kind about the faulted drone,
/// or null.
/// Whether drone k would notice a fault through drone id: the faulted drone itself, or, for a
/// network fault, a drone across it from k.
bool Across(const FaultRecord& fault, int k, int id) {
  if (!fault.network()) return id == fault.drone;
  const auto on_side = [&](int d) {
    return std::find(fault.side.begin(), fault.side.end(), d) != fault.side.end();
  };
  if (id == k) return false;
  return on_side(k) != on_side(id) || (on_side(k) && fault.action.rfind("loss", 0) == 0);
}

json NoticeDelay(const DroneReport& report, int k, const FaultRecord& fault,
                 const std::string& kind) {
  std::optional<std::int64_t> first;
  for (const PeerEventRecord& e : report.peer_events) {
    if (e.kind != kind || !Across(fault, k, e.id) || e.wall_ns < fault.wall_ns) continue;
    if (!first || e.wall_ns < *first) first = e.wall_ns;
  }
  if (!first) return nullptr;
  return NsToSeconds(*first - fault.wall_ns);
}

/// Why a drone has no notice time for a fault (its log had no such event after it).
std::string NoNoticeReason(const DroneReport& report, const FaultRecord& fault,
                           const std::string& kind) {
  const std::string about =
      fault.network() ? "a drone across it" : "drone " + std::to_string(fault.drone);
  return "no " + kind + " event about " + about + " after the fault in its log (it ended: " +
         (report.exit_reason.empty() ? std::string("unknown") : report.exit_reason) + ")";
}

}  // namespace

Ending EndingOf(const ProcessOutcome& o) {
  // sprr_agent's exit codes for "no start from / lost the referee" and "refused to fly"
  // (core/mission_runner.h).
  if (o.exited) {
    if (o.exit_code == 0) return Ending::kClean;
    if (o.drone >= 0 && o.exit_code == kExitNoReferee) return Ending::kNoVerdict;
    if (o.drone >= 0 && o.exit_code == kExitClockOffset) return Ending::kRefused;
    return Ending::kFailed;
  }
  if (o.expected) return Ending::kFaultKilled;
  if (o.stopped_at_end) return Ending::kClean;
  return o.forced_by_launcher ? Ending::kHung : Ending::kCrashed;
}

const char* ToString(Ending ending) {
  switch (ending) {
    case Ending::kClean:
      return "clean";
    case Ending::kNoVerdict:
      return "no_verdict";
    case Ending::kRefused:
      return "refused";
    case Ending::kFailed:
      return "failed";
    case Ending::kCrashed:
      return "crashed";
    case Ending::kHung:
      return "hung";
    case Ending::kFaultKilled:
      return "fault_killed";
  }
  return "?";
}

bool IsCrash(const ProcessOutcome& outcome) {
  const Ending e = EndingOf(outcome);
  return e == Ending::kFailed || e == Ending::kCrashed || e == Ending::kHung;
}

RunSummaryView WriteRunSummary(const std::string& run_dir, const Scenario& scenario, int domain_id,
                               const std::vector<ProcessOutcome>& processes,
                               const std::vector<FaultRecord>& faults) {
  const fs::path dir(run_dir);
  RunSummaryView view;
  std::vector<std::string> missing;
  std::vector<std::string> truncated;
  // An unparseable JSON report gives nothing: missing (and truncated). A timing CSV with a cut
  // or malformed row still gives its complete rows: truncated only.
  const auto note = [&](const std::string& name, FileState state, bool partial_is_usable) {
    if (state == FileState::kOk) return;
    if (state == FileState::kAbsent || !partial_is_usable) missing.push_back(name);
    if (state == FileState::kTruncated) truncated.push_back(name);
  };

  json referee_json;
  const FileState referee_state = StateOf(ReadReport(dir / kRefereeReportFile, &referee_json));
  note(kRefereeReportFile, referee_state, false);
  RefereeReport referee;
  if (referee_state == FileState::kOk) FromJson(referee_json, &referee);
  const bool has_referee = referee_state == FileState::kOk;
  const auto has = [&](const char* key) { return has_referee && referee.Has(key); };
  const auto field = [&](const char* key) { return has(key) ? referee_json[key] : json(nullptr); };

  json s;
  s["scenario"] = scenario.name;
  s["run_dir"] = run_dir;
  s["domain_id"] = domain_id;
  s["phase"] = field("phase");
  s["reason"] = field("reason");
  if (has("phase")) view.phase = referee.phase;
  if (has("reason")) view.reason = referee.reason;
  view.captured = has("captured") && referee.captured;
  s["captured"] = view.captured;
  view.capture_time_s = view.captured && has("capture_time_s") ? referee.capture_time_s : kNaN;
  s["capture_time_s"] = OrNull(view.capture_time_s);
  view.captured_by = view.captured && has("captured_by") ? referee.captured_by : -1;
  s["captured_by"] = view.captured_by >= 0 ? json(view.captured_by) : json(nullptr);

  const std::optional<double> separation = referee.min_pursuer_separation_m;
  view.min_pursuer_separation_m = separation.value_or(kNaN);
  s["min_pursuer_separation_m"] = OrNull(separation);

  // Per drone: its report and its timing file.
  const int num_drones = scenario.num_drones();
  std::optional<double> clearance = referee.min_obstacle_clearance_m;
  json rejected_by_reason = json::object();
  json rejected_by_process = json::object();
  std::uint64_t rejected = has_referee ? AddRejects(referee.rejected, rejected_by_reason) : 0;
  if (has_referee) rejected_by_process["referee"] = rejected;
  json drones = json::object();
  std::vector<DroneReport> reports(static_cast<std::size_t>(num_drones));
  std::vector<char> has_report(static_cast<std::size_t>(num_drones), 0);
  StageSamples all_stages;
  json timing_by_drone = json::object();
  json cpu_by_drone = json::object();
  json deadlines_by_drone = json::object();
  // Per loop, over the drones: runs and misses summed, lateness the worst drone's.
  std::map<std::string, DeadlineReport> deadlines = {
      {"control", {}}, {"state", {}}, {"replan", {}}};
  std::map<std::string, std::vector<std::vector<double>>> miss_times;  // per loop, per drone
  std::vector<double> cpu_values;
  std::vector<double> pinned_phases;
  view.cpu_percent_by_drone.assign(static_cast<std::size_t>(num_drones), kNaN);
  for (int k = 0; k < num_drones; ++k) {
    const std::string key = std::to_string(k);
    // An outside process flew it (team.external): the referee judged it, it left no files here.
    if (scenario.IsExternal(k)) {
      drones[key] = "external";
      continue;
    }
    const std::string report_name = DroneReportFile(k);
    DroneReport& report = reports[static_cast<std::size_t>(k)];
    json report_json;
    const FileState state = StateOf(ReadReport(dir / report_name, &report_json));
    note(report_name, state, false);
    if (state == FileState::kOk) {
      has_report[static_cast<std::size_t>(k)] = 1;
      FromJson(report_json, &report);
      drones[key] = report_json;
      if (report.Has("min_obstacle_clearance_m")) {
        const double c = report.min_obstacle_clearance_m;
        clearance = clearance ? std::min(*clearance, c) : c;
      }
      const std::uint64_t n = AddRejects(report.rejected, rejected_by_reason);
      rejected += n;
      rejected_by_process[DroneName(k)] = n;
      if (report.Has("deadlines")) {
        deadlines_by_drone[key] = report_json["deadlines"];
        for (auto& [loop, total] : deadlines) {
          const DeadlineReport& d = loop == "control" ? report.deadlines.control
                                    : loop == "state" ? report.deadlines.state
                                                      : report.deadlines.replan;
          total.runs += d.runs;
          total.missed += d.missed;
          total.p99_late_ms = std::max(total.p99_late_ms, d.p99_late_ms);
          total.max_late_ms = std::max(total.max_late_ms, d.max_late_ms);
          miss_times[loop].push_back(d.missed_at_s);
        }
      }
      if (report.Has("control_priority") && report.control_priority > 0) ++view.realtime_drones;
      if (report.Has("cpu") && report.cpu >= 0) {
        ++view.pinned_drones;
        pinned_phases.push_back(report.Has("tick_phase") ? report.tick_phase : 0.0);
      }
      if (report.Has("cpu_latency_us") && report.cpu_latency_us >= 0) {
        ++view.latency_bound_drones;
        view.cpu_latency_us = view.cpu_latency_us < 0
                                  ? report.cpu_latency_us
                                  : std::min(view.cpu_latency_us, report.cpu_latency_us);
      }
      if (report.Has("log_waits")) view.log_waits += report.log_waits;
      if (report.Has("planner_priority") && report.planner_priority > 0)
        ++view.realtime_planner_drones;
      if (report.Has("cpu_percent")) {
        cpu_by_drone[key] = report.cpu_percent;
        cpu_values.push_back(report.cpu_percent);
        view.cpu_percent_by_drone[static_cast<std::size_t>(k)] = report.cpu_percent;
      }
      if (report.cpu_percent_by_thread) {
        view.mean_cpu_by_thread += *report.cpu_percent_by_thread;
        view.mean_cpu_without_vehicle_percent +=
            report.cpu_percent - report.cpu_percent_by_thread->vehicle_model;
        ++view.cpu_by_thread_drones;
      }
    } else {
      drones[key] = nullptr;
    }

    const std::string timing_name = DroneTimingFile(k);
    const TimingFile timing = ReadTimingCsv(dir / timing_name);
    note(timing_name, timing.state, true);
    if (timing.state == FileState::kAbsent) continue;
    json per_stage = json::object();
    for (const auto& [stage, samples] : timing.stages) {
      per_stage[stage] = StageStats(samples);
      auto& all = all_stages[stage];
      all.insert(all.end(), samples.begin(), samples.end());
    }
    timing_by_drone[key] = per_stage;
  }

  view.min_obstacle_clearance_m = clearance.value_or(kNaN);
  s["min_obstacle_clearance_m"] = OrNull(clearance);
  const MissionConfig& mission = scenario.mission;
  s["r_capture_m"] = mission.r_capture_m;
  s["r_safe_m"] = mission.r_safe_m;
  const Box& q = scenario.world.bounds;
  s["world"] = {{"min_m", {q.min.x(), q.min.y(), q.min.z()}},
                {"max_m", {q.max.x(), q.max.y(), q.max.z()}}};
  s["num_pursuers"] = mission.num_pursuers;
  s["t_limit_s"] = mission.t_limit_s;

  const Judge judge(mission.num_pursuers, mission.r_capture_m, mission.r_safe_m);
  view.separation_ok = separation && !judge.SeparationBreach(*separation);
  view.clearance_ok = clearance && !judge.ClearanceBreach(*clearance);
  s["safety"] = {
      {"separation_ok", separation ? json(view.separation_ok) : json(nullptr)},
      {"clearance_ok", clearance ? json(view.clearance_ok) : json(nullptr)},
      {"separation_breaches", field("separation_breaches")},
      {"clearance_breaches", field("clearance_breaches")},
  };

  view.rejected_messages = rejected;
  s["rejected_messages"] = rejected;
  s["rejected_by_reason"] = rejected_by_reason;
  s["rejected_by_process"] = rejected_by_process;

  json crashed = json::array();
  json all_processes = json::array();
  for (const ProcessOutcome& p : processes) {
    all_processes.push_back(ProcessJson(p));
    if (!IsCrash(p)) continue;
    crashed.push_back({{"name", p.name},
                       {"ending", ToString(EndingOf(p))},
                       {"exit_code", p.exited ? json(p.exit_code) : json(nullptr)},
                       {"signal", p.exited ? json(nullptr) : json(p.signal)}});
    view.crashed_names.push_back(p.name);
  }
  view.crashed_processes = static_cast<int>(crashed.size());
  s["crashed_processes"] = crashed;
  json without_verdict = json::array();
  for (const ProcessOutcome& p : processes)
    if (EndingOf(p) == Ending::kNoVerdict || EndingOf(p) == Ending::kRefused) {
      without_verdict.push_back(p.name);
      view.no_verdict_names.push_back(p.name);
    }
  s["without_verdict"] = without_verdict;
  s["processes"] = all_processes;

  json timing = json::object();
  for (const auto& [stage, samples] : all_stages) timing[stage] = StageStats(samples);
  s["timing_ms"] = timing;
  s["timing_ms_by_drone"] = timing_by_drone;
  json deadline_totals = json::object();
  std::map<std::string, std::uint64_t> together;
  for (const auto& [loop, total] : deadlines) {
    together[loop] = MissedTogether(miss_times[loop]);
    std::uint64_t timed = 0;
    for (const std::vector<double>& times : miss_times[loop]) timed += times.size();
    if (loop == "control") view.missed_control_timed = timed;
    deadline_totals[loop] = {{"runs", total.runs},
                             {"missed", total.missed},
                             {"missed_timed", timed},
                             {"missed_together", together[loop]},
                             {"p99_late_ms_max", total.p99_late_ms},
                             {"max_late_ms", total.max_late_ms}};
  }
  s["deadlines"] = deadline_totals;
  s["log_waits"] = view.log_waits;
  s["realtime_control_drones"] = view.realtime_drones;
  s["realtime_planner_drones"] = view.realtime_planner_drones;
  s["pinned_drones"] = view.pinned_drones;
  std::sort(pinned_phases.begin(), pinned_phases.end());
  for (std::size_t k = 0; k < pinned_phases.size(); ++k)
    if (k == 0 || pinned_phases[k] - pinned_phases[k - 1] > 1e-6) ++view.tick_phases;
  s["tick_phases"] = view.tick_phases;
  s["cpu_latency"] = {{"drones", view.latency_bound_drones},
                      {"us", view.cpu_latency_us >= 0 ? json(view.cpu_latency_us) : json(nullptr)}};
  s["deadlines_by_drone"] = deadlines_by_drone;
  view.missed_control = deadlines["control"].missed;
  view.missed_control_together = together["control"];
  view.missed_state = deadlines["state"].missed;
  view.missed_replan = deadlines["replan"].missed;
  view.control_p99_late_ms = deadlines["control"].p99_late_ms;
  if (timing.contains("replan_cycle")) {
    view.replan_p50_ms = timing["replan_cycle"]["p50"].is_number()
                             ? timing["replan_cycle"]["p50"].get<double>()
                             : kNaN;
    view.replan_p99_ms = timing["replan_cycle"]["p99"].is_number()
                             ? timing["replan_cycle"]["p99"].get<double>()
                             : kNaN;
  } else {
    view.replan_p50_ms = view.replan_p99_ms = kNaN;
  }

  view.mean_cpu_percent = kNaN;
  std::optional<double> cpu_max;
  if (!cpu_values.empty()) {
    double sum = 0.0;
    for (const double c : cpu_values) sum += c;
    view.mean_cpu_percent = sum / static_cast<double>(cpu_values.size());
    cpu_max = *std::max_element(cpu_values.begin(), cpu_values.end());
  }
  json by_thread = nullptr;
  std::optional<double> without_vehicle;
  if (view.cpu_by_thread_drones > 0) {
    const double n = view.cpu_by_thread_drones;
    view.mean_cpu_by_thread = view.mean_cpu_by_thread * (1.0 / n);
    by_thread = view.mean_cpu_by_thread;
    view.mean_cpu_without_vehicle_percent /= n;
    without_vehicle = view.mean_cpu_without_vehicle_percent;
  } else {
    view.mean_cpu_without_vehicle_percent = kNaN;
  }
  s["cpu_percent"] = {{"mean", OrNull(view.mean_cpu_percent)},
                      {"max", OrNull(cpu_max)},
                      {"by_drone", cpu_by_drone},
                      {"by_thread", by_thread},
                      {"mean_without_vehicle_model", OrNull(without_vehicle)}};
  s["drones"] = drones;

  json fault_list = json::array();
  for (const FaultRecord& f : faults) {
    const std::string kind = f.action == "resume" || f.undo ? "peer_regained" : "peer_lost";
    json noticed = json::object();
    json unnoticed = json::object();
    // A hung planner is the drone's own trouble: it stays in sight, nobody is to notice; nor is
    // a discovery server in sight (drones that have met need it no more).
    const bool seen = f.action != "hang_planner" && f.action != "release_planner" && !f.server();
    for (int k = 0; seen && k < num_drones; ++k) {
      if (k == f.drone || !has_report[static_cast<std::size_t>(k)]) continue;
      const DroneReport& report = reports[static_cast<std::size_t>(k)];
      noticed[std::to_string(k)] = NoticeDelay(report, k, f, kind);
      if (noticed[std::to_string(k)].is_null())
        unnoticed[std::to_string(k)] = NoNoticeReason(report, f, kind);
    }
    json entry = {{"wall_ns", f.wall_ns},
                  {"drone", f.network() || f.server() ? json(nullptr) : json(f.drone)},
                  {"action", f.action},
                  {"noticed_by", noticed},
                  {"not_noticed_because", unnoticed}};
    if (f.server()) {
      // Each drone's own word on what it lost afterwards: the peers it logged lost.
      entry["process"] = MemberName(f.drone);
      json lost = json::object();
      for (int k = 0; k < num_drones; ++k) {
        if (!has_report[static_cast<std::size_t>(k)]) continue;
        std::set<int> ids;
        for (const PeerEventRecord& e : reports[static_cast<std::size_t>(k)].peer_events)
          if (e.kind == "peer_lost" && e.wall_ns >= f.wall_ns) ids.insert(e.id);
        lost[std::to_string(k)] = ids;
      }
      entry["peers_lost_after"] = lost;
    }
    if (f.network()) {
      entry["hosts"] = f.hosts;
      entry["drones_on_hosts"] = f.side;
      entry["detail"] = f.detail;
    }
    fault_list.push_back(entry);
  }
  s["faults"] = fault_list;
  s["lost_drones"] = field("lost_drones");
  s["missing_at_start"] = field("missing_at_start");
  s["missing_files"] = missing;
  s["truncated_files"] = truncated;
  view.missing_files = missing;

  const fs::path final_path = dir / kSummaryFile;
  const fs::path temp_path = dir / (std::string(kSummaryFile) + ".tmp");
  {
    std::ofstream out(temp_path, std::ios::trunc);
    out << s.dump(2, ' ', false, json::error_handler_t::replace) << '\n';
    if (!out) throw std::runtime_error(temp_path.string() + ": cannot write the run summary");
  }
  std::error_code error;
  fs::rename(temp_path, final_path, error);
  if (error)
    throw std::runtime_error(final_path.string() +
                             ": cannot write the run summary: " + error.message());
  return view;
}

}  // namespace sprr::agents
