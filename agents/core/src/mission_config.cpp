#include "sprr/agents/core/mission_config.h"

#include <algorithm>
#include <cmath>

namespace sprr::agents {
namespace {

int TicksPer(double control_rate_hz, double rate_hz) {
  return std::max(1, static_cast<int>(std::lround(control_rate_hz / rate_hz)));
}

}  // namespace

MissionConfig MissionConfig::ForFidelity(dynamics::Fidelity fidelity) {
  MissionConfig c;
  c.fidelity = fidelity;
  switch (fidelity) {
    case dynamics::Fidelity::kKinematic:
      // One decision and one step per 0.1 s, from the same snapshot (every drone publishes
      // each tick before any decides).
      c.planning_margin_m = 0.01;  // rounding only
      c.control_rate_hz = 10.0;
      c.state_rate_hz = 10.0;
      c.replan_rate_hz = 10.0;
      break;
    case dynamics::Fidelity::kTrajectory:
      c.planning_margin_m = 0.03;  // > the 1 cm residual a checked trajectory may have
      c.control_rate_hz = 100.0;
      break;
    case dynamics::Fidelity::kFull:
      c.planning_margin_m = 0.06;  // plus tracking error, a few centimetres at 1 m/s
      c.control_rate_hz = 500.0;   // one controller tick per step, fresh reference each tick
      break;
  }
  return c;
}

DroneConfig DroneConfigFor(const MissionConfig& mission, int id) {
  DroneConfig dc;
  dc.id = id;
  dc.role = mission.RoleOf(id);
  dc.method = mission.method;
  dc.policy = mission.policy;
  dc.sprr.world = mission.world;
  dc.sprr.r_plan_m = mission.r_plan_m();
  dc.sprr.sensing_range_m = mission.sensing_range_m;
  // Tracked drones may sit a little outside their new region: half the margin is theirs.
  if (mission.fidelity != dynamics::Fidelity::kKinematic)
    dc.sprr.outside_tolerance_m = 0.5 * mission.planning_margin_m;
  dc.evasion.v_max_mps = mission.v_max_mps;
  dc.goal_lookahead_m = mission.goal_lookahead_m;
  dc.plan_past_evader = mission.plan_past_evader;
  // The endgame is for rings that cannot close; where they close alone (the kinematic planning
  // radius) holding back would only open the ring (a GP evader then escaped).
  dc.pursuit = planner::EndgameParams(mission.r_plan_m(), mission.r_capture_m, dc.pursuit);
  return dc;
}

planner::LocalPlannerConfig LocalPlannerFor(const MissionConfig& mission) {
  planner::LocalPlannerConfig local = mission.local;
  local.front_end.v_max_mps = mission.v_max_mps;
  local.front_end.a_max_mps2 = mission.a_max_mps2;
  local.back_end.v_max_mps = mission.v_max_mps;
  local.back_end.a_max_mps2 = mission.a_max_mps2;
  return local;
}

int StaggeredReplanPhase(int id, int replan_every_ticks) {
  constexpr int kFirstPhaseTicks = 2;  // after the state tick, so that its samples have arrived
  constexpr int kStrideTicks = 4;
  const int span = replan_every_ticks - kFirstPhaseTicks;
  if (span <= 0) return replan_every_ticks - 1;
  return kFirstPhaseTicks + (id * kStrideTicks) % span;
}

AgentConfig AgentConfigFor(const MissionConfig& mission, int id, const Eigen::Vector3d& start) {
  AgentConfig c;
  c.drone = DroneConfigFor(mission, id);
  c.local = LocalPlannerFor(mission);
  c.vehicle = mission.vehicle;
  c.vehicle.control_rate_hz = mission.control_rate_hz;
  c.vehicle.kinematic.v_max_mps = mission.v_max_mps;
  c.fidelity = mission.fidelity;
  c.start = start;
  c.control_dt_s = 1.0 / mission.control_rate_hz;
  c.state_every_ticks = TicksPer(mission.control_rate_hz, mission.state_rate_hz);
  c.replan_every_ticks = TicksPer(mission.control_rate_hz, mission.replan_rate_hz);
  c.replan_phase_ticks = StaggeredReplanPhase(id, c.replan_every_ticks);
  c.replan_from_measured_m = mission.replan_from_measured_m;
  c.v_max_mps = mission.v_max_mps;
  c.peer_lost_after_s = mission.peer_lost_after_s;
  return c;
}

ValidationLimits ValidationLimitsFor(const MissionConfig& mission, int self_id) {
  ValidationLimits limits;
  limits.world = mission.world;
  limits.max_speed_mps = kPlausibleSpeedFactor * mission.v_max_mps;
  limits.max_accel_mps2 = kPlausibleAccelFactor * mission.a_max_mps2;
  limits.self_id = self_id;
  limits.roles.clear();
  for (int id = 0; id < mission.num_drones(); ++id) limits.roles.push_back(mission.RoleOf(id));
  return limits;
}

}  // namespace sprr::agents
