#include "sprr/agents/core/run_files.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "sprr/agents/core/mission_config.h"

namespace sprr::agents {
namespace {

using nlohmann::json;

json OrNull(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? json(*v) : json(nullptr);
}

/// Reads j[key] into *out when it holds a value of out's type; else records key as absent.
template <typename T>
void Take(const json& j, const char* key, T* out, std::set<std::string>* absent) {
  const auto it = j.find(key);
  bool ok = it != j.end();
  if (ok) {
    if constexpr (std::is_same_v<T, bool>) {
      ok = it->is_boolean();
    } else if constexpr (std::is_same_v<T, std::string>) {
      ok = it->is_string();
    } else if constexpr (std::is_unsigned_v<T>) {
      // A negative count is unreadable, not a huge one.
      ok = it->is_number_unsigned() || (it->is_number_integer() && it->get<std::int64_t>() >= 0);
    } else if constexpr (std::is_integral_v<T>) {
      ok = it->is_number_integer();
    } else if constexpr (std::is_floating_point_v<T>) {
      ok = it->is_number() && std::isfinite(it->get<double>());
    } else {
      ok = it->is_array();
      if (ok) {
        for (const json& e : *it) ok = ok && e.is_number();
      }
    }
  }
  if (!ok) {
    absent->insert(key);
    return;
  }
  *out = it->get<T>();
}

void TakeOptional(const json& j, const char* key, std::optional<double>* out,
                  std::set<std::string>* absent) {
  double v = 0.0;
  Take(j, key, &v, absent);
  if (absent->count(key) == 0) *out = v;
}

}  // namespace

std::string DroneName(int id) { return "drone_" + std::to_string(id); }
std::string DroneReportFile(int id) { return DroneName(id) + ".json"; }
std::string DroneStateFile(int id) { return DroneName(id) + ".csv"; }
std::string DroneTimingFile(int id) { return DroneName(id) + "_timing.csv"; }
std::string DroneReplayFile(int id) { return DroneName(id) + "_replay.bin"; }
std::string DroneLogFile(int id) { return DroneName(id) + ".log"; }

RejectReport RejectReport::Of(const RejectCounters& counters) {
  RejectReport r;
  r.total = counters.total();
  for (int k = 1; k < kNumRejects; ++k)
    r.by_reason[ToString(static_cast<Reject>(k))] = counters.count(static_cast<Reject>(k));
  return r;
}

void to_json(json& j, const RejectReport& r) { j = json(r.by_reason); }

void to_json(json& j, const PeerEventRecord& e) {
  j = {{"kind", e.kind}, {"id", e.id}, {"t_s", e.t_s}, {"wall_ns", e.wall_ns}, {"age_s", e.age_s}};
}

void to_json(json& j, const DeadlineReport& d) {
  j = {{"runs", d.runs},
       {"missed", d.missed},
       {"p99_late_ms", d.p99_late_ms},
       {"max_late_ms", d.max_late_ms},
       {"missed_at_s", d.missed_at_s}};
}

void to_json(json& j, const DeadlineReports& d) {
  j = {{"control", d.control}, {"state", d.state}, {"replan", d.replan}};
}

bool FromJson(const json& j, DeadlineReport* d) {
  if (!j.is_object()) return false;
  std::set<std::string> missing;
  Take(j, "runs", &d->runs, &missing);
  Take(j, "missed", &d->missed, &missing);
  Take(j, "p99_late_ms", &d->p99_late_ms, &missing);
  Take(j, "max_late_ms", &d->max_late_ms, &missing);
  // Optional: reports of older runs have no miss times.
  const auto times = j.find("missed_at_s");
  if (times != j.end() && times->is_array()) {
    for (const json& t : *times) {
      if (d->missed_at_s.size() >= kMaxMissTimes) break;
      if (t.is_number() && std::isfinite(t.get<double>()))
        d->missed_at_s.push_back(t.get<double>());
    }
  }
  return missing.empty();
}

void to_json(json& j, const CpuByThread& c) {
  j = {{"control", c.control}, {"vehicle_model", c.vehicle_model},
       {"planner", c.planner}, {"send", c.send},
       {"logs", c.logs},       {"middleware", c.middleware}};
}

bool FromJson(const json& j, CpuByThread* c) {
  if (!j.is_object()) return false;
  std::set<std::string> missing;
  Take(j, "control", &c->control, &missing);
  Take(j, "vehicle_model", &c->vehicle_model, &missing);
  Take(j, "planner", &c->planner, &missing);
  Take(j, "send", &c->send, &missing);
  Take(j, "logs", &c->logs, &missing);
  Take(j, "middleware", &c->middleware, &missing);
  return missing.empty();
}

void to_json(json& j, const DroneReport& r) {
  j = json::object();
  j["id"] = r.id;
  j["role"] = r.role;
  j["joined_late"] = r.joined_late;
  j["exit_reason"] = r.exit_reason;
  j["flight_s"] = r.flight_s;
  j["cpu_s"] = r.cpu_s;
  j["cpu_percent"] = r.cpu_percent;
  j["cpu_percent_by_thread"] =
      r.cpu_percent_by_thread ? json(*r.cpu_percent_by_thread) : json(nullptr);
  j["control_priority"] = r.control_priority;
  j["planner_priority"] = r.planner_priority;
  j["send_priority"] = r.send_priority;
  j["cpu"] = r.cpu;
  j["cpu_latency_us"] = r.cpu_latency_us;
  j["tick_phase"] = r.tick_phase;
  j["replans"] = r.replans;
  j["unusable_regions"] = r.unusable_regions;
  j["failed_plans"] = r.failed_plans;
  j["braking_plans"] = r.braking_plans;
  j["vehicle_faults"] = r.vehicle_faults;
  j["min_obstacle_clearance_m"] = r.min_obstacle_clearance_m;
  j["rejected_messages"] = r.rejected.total;
  j["rejected_by_reason"] = r.rejected;
  j["superseded_sends"] = r.superseded_sends;
  j["log_waits"] = r.log_waits;
  j["deadlines"] = r.deadlines;
  j["peer_events"] = r.peer_events;
}

void to_json(json& j, const RefereeReport& r) {
  j = json::object();
  j["phase"] = r.phase;
  j["captured"] = r.captured;
  j["capture_time_s"] = r.capture_time_s;
  j["captured_by"] = r.captured_by;
  j["min_pursuer_separation_m"] = OrNull(r.min_pursuer_separation_m);
  j["min_obstacle_clearance_m"] = OrNull(r.min_obstacle_clearance_m);
  j["final_capture_distance_m"] = OrNull(r.final_capture_distance_m);
  j["separation_breaches"] = r.separation_breaches;
  j["clearance_breaches"] = r.clearance_breaches;
  j["lost_drones"] = r.lost_drones;
  j["missing_at_start"] = r.missing_at_start;
  j["reason"] = r.reason;
  j["rejected_messages"] = r.rejected.total;
  j["rejected_by_reason"] = r.rejected;
  j["r_capture_m"] = r.r_capture_m;
  j["r_safe_m"] = r.r_safe_m;
  j["t_limit_s"] = r.t_limit_s;
  j["num_pursuers"] = r.num_pursuers;
  j["world"] = {{"min_m", r.world_min_m}, {"max_m", r.world_max_m}};
  j["epoch_ns"] = r.epoch_ns;
}

bool FromJson(const json& j, RejectReport* r) {
  if (!j.is_object()) return false;
  for (const auto& [reason, count] : j.items()) {
    if (!count.is_number_integer() || count.get<std::int64_t>() < 0) continue;
    r->by_reason[reason] = count.get<std::uint64_t>();
  }
  return true;
}

/// The reject counts of a report: rejected_messages and rejected_by_reason.
void TakeRejects(const json& j, RejectReport* r, std::set<std::string>* absent) {
  std::int64_t total = 0;
  Take(j, "rejected_messages", &total, absent);
  r->total = total > 0 ? static_cast<std::uint64_t>(total) : 0;
  const auto it = j.find("rejected_by_reason");
  if (it == j.end() || !FromJson(*it, r)) absent->insert("rejected_by_reason");
}

bool FromJson(const json& j, DroneReport* r) {
  if (!j.is_object()) return false;
  std::set<std::string>* a = &r->absent;
  Take(j, "id", &r->id, a);
  Take(j, "role", &r->role, a);
  Take(j, "joined_late", &r->joined_late, a);
  Take(j, "exit_reason", &r->exit_reason, a);
  Take(j, "flight_s", &r->flight_s, a);
  Take(j, "cpu_s", &r->cpu_s, a);
  Take(j, "cpu_percent", &r->cpu_percent, a);
  // Optional: reports of older runs have no split, nor has a drone that could not measure one.
  CpuByThread by_thread;
  if (FromJson(j.value("cpu_percent_by_thread", json()), &by_thread))
    r->cpu_percent_by_thread = by_thread;
  else
    a->insert("cpu_percent_by_thread");
  Take(j, "control_priority", &r->control_priority, a);
  Take(j, "planner_priority", &r->planner_priority, a);
  Take(j, "send_priority", &r->send_priority, a);
  Take(j, "cpu", &r->cpu, a);
  Take(j, "cpu_latency_us", &r->cpu_latency_us, a);
  Take(j, "tick_phase", &r->tick_phase, a);
  Take(j, "replans", &r->replans, a);
  Take(j, "unusable_regions", &r->unusable_regions, a);
  Take(j, "failed_plans", &r->failed_plans, a);
  Take(j, "braking_plans", &r->braking_plans, a);
  Take(j, "vehicle_faults", &r->vehicle_faults, a);
  Take(j, "min_obstacle_clearance_m", &r->min_obstacle_clearance_m, a);
  TakeRejects(j, &r->rejected, a);
  Take(j, "superseded_sends", &r->superseded_sends, a);
  Take(j, "log_waits", &r->log_waits, a);
  const auto deadlines = j.find("deadlines");
  if (deadlines == j.end() || !deadlines->is_object() ||
      !FromJson(deadlines->value("control", json()), &r->deadlines.control) ||
      !FromJson(deadlines->value("state", json()), &r->deadlines.state) ||
      !FromJson(deadlines->value("replan", json()), &r->deadlines.replan))
    a->insert("deadlines");
  const auto events = j.find("peer_events");
  if (events == j.end() || !events->is_array()) {
    a->insert("peer_events");
  } else {
    for (const json& e : *events) {
      if (!e.is_object()) continue;
      PeerEventRecord rec;
      std::set<std::string> missing;
      Take(e, "kind", &rec.kind, &missing);
      Take(e, "id", &rec.id, &missing);
      Take(e, "t_s", &rec.t_s, &missing);
      Take(e, "wall_ns", &rec.wall_ns, &missing);
      Take(e, "age_s", &rec.age_s, &missing);
      // An event without who, what or when says nothing.
      if (missing.count("kind") || missing.count("id") || missing.count("wall_ns")) continue;
      r->peer_events.push_back(rec);
    }
  }
  return true;
}

bool FromJson(const json& j, RefereeReport* r) {
  if (!j.is_object()) return false;
  std::set<std::string>* a = &r->absent;
  Take(j, "phase", &r->phase, a);
  Take(j, "captured", &r->captured, a);
  Take(j, "capture_time_s", &r->capture_time_s, a);
  Take(j, "captured_by", &r->captured_by, a);
  TakeOptional(j, "min_pursuer_separation_m", &r->min_pursuer_separation_m, a);
  TakeOptional(j, "min_obstacle_clearance_m", &r->min_obstacle_clearance_m, a);
  TakeOptional(j, "final_capture_distance_m", &r->final_capture_distance_m, a);
  Take(j, "separation_breaches", &r->separation_breaches, a);
  Take(j, "clearance_breaches", &r->clearance_breaches, a);
  Take(j, "lost_drones", &r->lost_drones, a);
  Take(j, "missing_at_start", &r->missing_at_start, a);
  Take(j, "reason", &r->reason, a);
  TakeRejects(j, &r->rejected, a);
  Take(j, "r_capture_m", &r->r_capture_m, a);
  Take(j, "r_safe_m", &r->r_safe_m, a);
  Take(j, "t_limit_s", &r->t_limit_s, a);
  Take(j, "num_pursuers", &r->num_pursuers, a);
  Take(j, "epoch_ns", &r->epoch_ns, a);
  const auto world = j.find("world");
  if (world != j.end() && world->is_object()) {
    Take(*world, "min_m", &r->world_min_m, a);
    Take(*world, "max_m", &r->world_max_m, a);
  } else {
    a->insert("world");
  }
  return true;
}

void WriteReport(const std::string& path, const json& report) {
  std::ofstream f(path);
  f << report.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
  if (!f) throw std::runtime_error(path + ": cannot write the report");
}

ReportFile ReadReport(const std::string& path, json* out) {
  std::ifstream in(path);
  if (!in) return ReportFile::kAbsent;
  std::stringstream buffer;
  buffer << in.rdbuf();
  *out = json::parse(buffer.str(), nullptr, /*allow_exceptions=*/false);
  if (!out->is_object()) {
    *out = json::object();
    return ReportFile::kCutOff;
  }
  return ReportFile::kOk;
}

void SetMission(const MissionConfig& mission, RefereeReport* report) {
  report->r_capture_m = mission.r_capture_m;
  report->r_safe_m = mission.r_safe_m;
  report->t_limit_s = mission.t_limit_s;
  report->num_pursuers = mission.num_pursuers;
  const Box& q = mission.world;
  report->world_min_m = {q.min.x(), q.min.y(), q.min.z()};
  report->world_max_m = {q.max.x(), q.max.y(), q.max.z()};
}

void WriteMapPoints(const std::string& path, const perception::PointCloud& points) {
  std::ofstream f(path);
  f << "x,y,z\n";
  const std::size_t stride = std::max<std::size_t>(1, points.size() / kMaxMapPointsLogged);
  for (std::size_t i = 0; i < points.size(); i += stride)
    f << points[i].x() << "," << points[i].y() << "," << points[i].z() << "\n";
  if (!f) throw std::runtime_error(path + ": cannot write the map points");
}

}  // namespace sprr::agents
