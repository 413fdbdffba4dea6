#include "sprr/agents/core/referee.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "sprr/agents/core/clock.h"

namespace sprr::agents {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string Format(const char* fmt, double a, double b) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), fmt, a, b);
  return buf;
}

planner::SprrParams EvaderRegionParams(const MissionConfig& m) {
  planner::SprrParams params;
  params.world = m.world;
  params.r_plan_m = m.r_plan_m();
  params.sensing_range_m = m.sensing_range_m;
  return params;
}

}  // namespace

Referee::Referee(const MissionConfig& mission, const perception::KdTree* map,
                 std::int64_t started_ns)
    : mission_(mission),
      judge_(mission.num_pursuers, mission.r_capture_m, mission.r_safe_m),
      map_(map),
      evader_region_builder_(map, EvaderRegionParams(mission)),
      started_ns_(started_ns) {
  drones_.resize(static_cast<std::size_t>(mission_.num_drones()));
  in_clearance_breach_.assign(drones_.size(), 0);
  result_.min_pursuer_separation_m = kInf;
  result_.min_obstacle_clearance_m = kInf;
  status_.stamp_ns = started_ns;
}

double Referee::MissionTime(std::int64_t now_ns) const {
  if (status_.epoch_ns == 0) return NsToSeconds(now_ns - started_ns_);
  return NsToSeconds(now_ns - status_.epoch_ns);
}

void Referee::Event(double t_s, const std::string& kind, int drone, const std::string& detail) {
  events_.push_back({t_s, kind, drone, detail});
}

void Referee::OnState(const StateMsg& m) {
  if (m.id < 0 || m.id >= static_cast<int>(drones_.size())) return;
  Drone& d = drones_[static_cast<std::size_t>(m.id)];
  const double t_s = MissionTime(m.stamp_ns);
  if (!d.heard) Event(t_s, "drone_heard", m.id, ToString(m.health));
  d.heard = true;
  if (!d.ready && m.health != Health::kStarting) {
    d.ready = true;
    Event(t_s, "drone_ready", m.id, "");
  }
  if (d.lost) {
    d.lost = false;
    Event(t_s, "drone_regained", m.id, "");
  }
  if (m.health == Health::kFault && d.last.health != Health::kFault)
    Event(t_s, "vehicle_fault", m.id, "");
  d.last = m;
}

void Referee::Start(std::int64_t now_ns) {
  status_.phase = MissionPhase::kRunning;
  status_.epoch_ns = now_ns + SecondsToNs(kStartLeadS);
  std::string missing;
  for (std::size_t id = 0; id < drones_.size(); ++id) {
    if (drones_[id].ready) continue;
    result_.missing_at_start.push_back(static_cast<int>(id));
    missing += (missing.empty() ? "" : " ") + std::to_string(id);
  }
  std::string detail = missing.empty() ? "every drone ready" : "starting without drones " + missing;
  const std::string unheard = UnheardPairs();
  if (!unheard.empty()) detail += "; pursuers not hearing each other yet: " + unheard;
  if (all_ready_ns_ && now_ns > *all_ready_ns_)
    detail +=
        Format("; %.1f s after every drone was ready", NsToSeconds(now_ns - *all_ready_ns_), 0);
  Event(-kStartLeadS, "mission_start", -1, detail);
}

bool Referee::HearEachOther(int i, int j) const {
  const StateMsg& a = drones_[static_cast<std::size_t>(i)].last;
  const StateMsg& b = drones_[static_cast<std::size_t>(j)].last;
  return ((a.heard >> j) & 1U) != 0 && ((b.heard >> i) & 1U) != 0;
}

bool Referee::AllPursuersHearEachOther() const {
  for (int i = 0; i < mission_.num_pursuers; ++i)
    for (int j = i + 1; j < mission_.num_pursuers; ++j)
      if (!HearEachOther(i, j)) return false;
  return true;
}

std::string Referee::UnheardPairs() const {
  // The drones not ready are named as such already.
  const auto ready = [this](int id) { return drones_[static_cast<std::size_t>(id)].ready; };
  std::string out;
  for (int i = 0; i < mission_.num_pursuers; ++i) {
    for (int j = i + 1; j < mission_.num_pursuers; ++j) {
      if (!ready(i) || !ready(j) || HearEachOther(i, j)) continue;
      out += (out.empty() ? "" : " ") + std::to_string(i) + "-" + std::to_string(j);
    }
  }
  return out;
}

void Referee::End(MissionPhase phase, double t_s, const std::string& reason, std::int64_t now_ns) {
  // An ended status carries an epoch (Validator: kMalformed without one).
  if (status_.epoch_ns == 0) status_.epoch_ns = now_ns;
  status_.phase = phase;
  status_.reason = reason.substr(0, kMaxReasonLength);
  result_.phase = phase;
  result_.captured = phase == MissionPhase::kCaptured;
  result_.capture_time_s = std::max(0.0, t_s);
  result_.captured_by = status_.captured_by;
  result_.reason = status_.reason;
  if (has_sample_) result_.final_capture_distance_m = sample_.capture_distance_m;
  Event(t_s, std::string("mission_") + ToString(phase), status_.captured_by, reason);
}

void Referee::Abort(std::int64_t now_ns, const std::string& reason) {
  if (ended()) return;
  End(MissionPhase::kAborted, MissionTime(now_ns), reason, now_ns);
}

double Referee::EvaderVolume(const std::vector<Eigen::Vector3d>& p, const std::vector<char>& live) {
  const auto evader = static_cast<std::size_t>(mission_.num_pursuers);
  if (!live[evader]) return 0.0;
  planner::AgentPosition self{static_cast<int>(evader), Role::kEvader, p[evader], 0.0};
  std::vector<planner::AgentPosition> others;
  for (std::size_t i = 0; i < evader; ++i)
    if (live[i]) others.push_back({static_cast<int>(i), Role::kPursuer, p[i], 0.0});
  evader_region_builder_.Build(self, others, &evader_region_);
  return evader_region_.polytope.empty() ? 0.0 : evader_region_.polytope.Volume();
}

void Referee::Evaluate(std::int64_t now_ns) {
  const double t_s = MissionTime(now_ns);
  const int n = mission_.num_pursuers;
  // Lost drones bound nothing and are not judged.
  std::int64_t latest_ns = 0;
  for (std::size_t id = 0; id < drones_.size(); ++id) {
    Drone& d = drones_[id];
    if (!d.heard) continue;
    const double age_s = NsToSeconds(now_ns - d.last.stamp_ns);
    if (!d.lost && age_s > mission_.peer_lost_after_s) {
      d.lost = true;
      result_.lost_drones.push_back(static_cast<int>(id));
      Event(t_s, "drone_lost", static_cast<int>(id), Format("newest sample %.2f s old", age_s, 0));
    }
    if (!d.lost) latest_ns = std::max(latest_ns, d.last.stamp_ns);
  }
  // Everyone at one instant: the newest stamp among the live drones.
  std::vector<Eigen::Vector3d> p(drones_.size(), Eigen::Vector3d::Constant(kInf));
  std::vector<char> live(drones_.size(), 0);
  for (std::size_t id = 0; id < drones_.size(); ++id) {
    const Drone& d = drones_[id];
    if (!d.heard || d.lost || d.last.stamp_ns < status_.epoch_ns) continue;
    const double dt_s = NsToSeconds(latest_ns - d.last.stamp_ns);
    p[id] = d.last.p + d.last.v * dt_s;
    live[id] = 1;
  }
  const auto evader = static_cast<std::size_t>(n);
  RefereeSample s;
  s.t_s = NsToSeconds(latest_ns - status_.epoch_ns);
  s.capture_distance_m = kInf;
  s.min_pursuer_separation_m = kInf;
  s.min_obstacle_clearance_m = kInf;
  if (status_.evader_volume_m3 == 0.0 ||
      now_ns - evader_region_ns_ >= SecondsToNs(kEvaderRegionPeriodS)) {
    status_.evader_volume_m3 = EvaderVolume(p, live);
    evader_region_ns_ = now_ns;
  }
  s.evader_volume_m3 = status_.evader_volume_m3;
  const Measurement m = judge_.Measure(p, &live);
  s.capture_distance_m = m.capture_distance_m;
  s.min_pursuer_separation_m = m.min_pursuer_separation_m;
  const int closest = m.closest_pursuer;
  for (std::size_t id = 0; id < drones_.size(); ++id) {
    if (!live[id]) continue;
    const double c = map_->NearestDistance(p[id]);
    s.min_obstacle_clearance_m = std::min(s.min_obstacle_clearance_m, c);
    const bool breach = judge_.ClearanceBreach(c);
    if (breach && !in_clearance_breach_[id]) {
      ++result_.clearance_breaches;
      Event(s.t_s, "clearance_breach", static_cast<int>(id),
            Format("%.3f m from the map (r_s %.2f m)", c, mission_.r_safe_m));
    }
    in_clearance_breach_[id] = breach;
  }
  const bool sep_breach = judge_.SeparationBreach(s.min_pursuer_separation_m);
  if (sep_breach && !in_separation_breach_) {
    ++result_.separation_breaches;
    Event(s.t_s, "separation_breach", -1,
          Format("pursuers %.3f m apart (2 r_s %.2f m)", s.min_pursuer_separation_m,
                 2.0 * mission_.r_safe_m));
  }
  in_separation_breach_ = sep_breach;
  if (s.t_s >= 0.0) {
    result_.min_pursuer_separation_m =
        std::min(result_.min_pursuer_separation_m, s.min_pursuer_separation_m);
    result_.min_obstacle_clearance_m =
        std::min(result_.min_obstacle_clearance_m, s.min_obstacle_clearance_m);
    sample_ = s;
    has_sample_ = true;
  }
  status_.capture_distance_m = std::isfinite(s.capture_distance_m) ? s.capture_distance_m : 0.0;

  if (judge_.Captured(m)) {
    status_.captured_by = closest;
    End(MissionPhase::kCaptured, s.t_s,
        Format("pursuer %.0f within %.3f m of the evader", closest, s.capture_distance_m), now_ns);
  } else if (drones_[evader].lost && EvaderSilentS(now_ns) > mission_.peer_rejoin_s) {
    End(MissionPhase::kAborted, t_s,
        Format("the evader was lost for more than %.1f s (peers.rejoin_s)", mission_.peer_rejoin_s,
               0),
        now_ns);
  } else if (t_s >= mission_.t_limit_s) {
    End(MissionPhase::kTimeout, t_s, Format("no capture within %.0f s", mission_.t_limit_s, 0),
        now_ns);
  }
}

double Referee::EvaderSilentS(std::int64_t now_ns) const {
  return NsToSeconds(now_ns -
                     drones_[static_cast<std::size_t>(mission_.num_pursuers)].last.stamp_ns);
}

bool Referee::Update(std::int64_t now_ns) {
  const MissionPhase before = status_.phase;
  status_.stamp_ns = now_ns;
  if (status_.phase == MissionPhase::kWaiting) {
    const bool all_ready =
        std::all_of(drones_.begin(), drones_.end(), [](const Drone& d) { return d.ready; });
    const double waited_s = NsToSeconds(now_ns - started_ns_);
    const auto evader = static_cast<std::size_t>(mission_.num_pursuers);
    const bool enough = drones_[evader].ready &&
                        std::any_of(drones_.begin(), drones_.begin() + mission_.num_pursuers,
                                    [](const Drone& d) { return d.ready; });
    // Pursuers that have not heard each other yet (discovery on a lossy link can take many
    // seconds) would fly bounded by the planes of their starts (PeerTable::ExpectTeam): they
    // are waited for as drones not ready are.
    if (all_ready && !all_ready_ns_) all_ready_ns_ = now_ns;
    if ((all_ready && AllPursuersHearEachOther()) || (waited_s >= mission_.peer_wait_s && enough)) {
      Start(now_ns);
    } else if (waited_s >= mission_.peer_wait_s) {
      End(MissionPhase::kAborted, -1.0,
          "drones missing after " + Format("%.0f s of waiting", mission_.peer_wait_s, 0), now_ns);
    }
  } else if (status_.phase == MissionPhase::kRunning && now_ns >= status_.epoch_ns) {
    Evaluate(now_ns);
  }
  status_.t_s = status_.epoch_ns == 0 ? 0.0 : MissionTime(now_ns);
  return status_.phase != before;
}

std::vector<RefereeEvent> Referee::TakeEvents() {
  std::vector<RefereeEvent> out;
  out.swap(events_);
  return out;
}

std::vector<int> Referee::LostDrones() const {
  std::vector<int> out;
  for (std::size_t id = 0; id < drones_.size(); ++id)
    if (drones_[id].lost) out.push_back(static_cast<int>(id));
  return out;
}

bool Referee::EveryDroneLeft() const {
  return std::all_of(drones_.begin(), drones_.end(), [](const Drone& d) {
    return d.heard && (d.lost || d.last.health == Health::kDone);
  });
}

std::int64_t Referee::NewestStampNs(int id) const {
  if (id < 0 || id >= static_cast<int>(drones_.size())) return 0;
  return drones_[static_cast<std::size_t>(id)].last.stamp_ns;
}

}  // namespace sprr::agents
