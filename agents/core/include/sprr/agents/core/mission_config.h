#pragma once
// One mission's settings, and the one place they become the settings of each drone
// (DESIGN.md sections 1 and 3). Every binary, the simulator and the tests build a mission the
// same way: MissionConfig::ForFidelity, or ToMissionConfig(scenario) (config/scenario.h), then
// AgentConfigFor per drone. Rates stay in Hz here; AgentConfigFor turns them into control
// ticks. v_max, a_max and the radii are set once, here, and copied into the floors' structs
// (planner, dynamics) only by the functions below.
//
// Radii: r_safe_m is the paper's r_s, what safety is judged against; regions are built with
// the planning radius r_plan_m() = r_s + planning_margin_m, which covers what the motion layer
// cannot promise exactly (rounding of kinematic steps, the residual a checked MINCO trajectory
// may keep, tracking error at full fidelity).

#include <Eigen/Core>
#include <vector>

#include "sprr/agents/core/agent.h"
#include "sprr/agents/core/drone_logic.h"
#include "sprr/agents/core/messages.h"
#include "sprr/agents/core/validate.h"
#include "sprr/dynamics/vehicle.h"
#include "sprr/perception/geometry.h"
#include "sprr/planner/local_planner.h"
#include "sprr/planner/strategy.h"

namespace sprr::agents {

struct MissionConfig {
  dynamics::Fidelity fidelity = dynamics::Fidelity::kFull;
  int num_pursuers = 4;  ///< ids 0..n-1; the evader is id n
  planner::PursuerMethod method = planner::PursuerMethod::kSprr;
  planner::EvaderPolicy policy = planner::EvaderPolicy::kMoveToCentroid;
  Box world = Box::DefaultWorld();  ///< Q

  double t_limit_s = 120.0;
  double r_capture_m = 0.4;         ///< r_c
  double r_safe_m = 0.3;            ///< r_s
  double planning_margin_m = 0.06;  ///< ForFidelity sets it per fidelity
  double v_max_mps = 1.0;
  double a_max_mps2 = 2.0;
  double sensing_range_m = 6.0;
  /// The motion layer of the pursuers, every method alike (DroneConfig::goal_lookahead_m and
  /// DroneConfig::plan_past_evader).
  double goal_lookahead_m = 1.0;
  bool plan_past_evader = true;

  /// The drone's own model and controller (kinematic: one decision and step per tick).
  double control_rate_hz = 500.0;
  double state_rate_hz = 50.0;   ///< AgentState publication
  double replan_rate_hz = 10.0;  ///< SPRR + strategy + Hybrid-A* + MINCO
  /// A peer whose newest state is older than this is lost (bounds nothing until heard again).
  double peer_lost_after_s = 0.5;
  /// The grace a lost drone has to be heard again: the referee aborts only once the evader has
  /// been silent this long, and a drone waits this much longer for a silent referee.
  double peer_rejoin_s = 15.0;
  /// The referee starts the mission once every drone is ready, or after this long with the
  /// drones that are (at least the evader and one pursuer).
  double peer_wait_s = 20.0;
  /// Full fidelity: a replan starts from the reference being flown while the measured position
  /// is within this of it, from the measured state otherwise.
  double replan_from_measured_m = 0.1;

  /// The planner's and the vehicle's own settings; their v_max, a_max and control rate are
  /// the mission's (AgentConfigFor overwrites them).
  planner::LocalPlannerConfig local;
  dynamics::VehicleConfig vehicle;

  /// Defaults for a fidelity: its planning margin and rates. kinematic: 10 Hz decisions and
  /// steps (paper eq. 1), margin 0.01 m (rounding); trajectory: 100 Hz motion, margin 0.03 m
  /// (the residual of a checked trajectory); full: 500 Hz control, margin 0.06 m (tracking).
  static MissionConfig ForFidelity(dynamics::Fidelity fidelity);

  /// The radius regions are built with.
  double r_plan_m() const { return r_safe_m + planning_margin_m; }
  int num_drones() const { return num_pursuers + 1; }
  int evader_id() const { return num_pursuers; }
  planner::Role RoleOf(int id) const {
    return id == num_pursuers ? planner::Role::kEvader : planner::Role::kPursuer;
  }
};

/// Drone `id`'s logic settings (pursuers 0..n-1, the evader n).
DroneConfig DroneConfigFor(const MissionConfig& mission, int id);
/// The local planner settings of the mission's drones (mission.local with its v_max, a_max).
planner::LocalPlannerConfig LocalPlannerFor(const MissionConfig& mission);
/// Drone `id`'s whole settings, starting at `start`: the one place rates become ticks.
AgentConfig AgentConfigFor(const MissionConfig& mission, int id, const Eigen::Vector3d& start);

/// The replan phase of drone `id`: 2 ticks after a state tick, then 4 ticks (8 ms at 500 Hz)
/// further per id, so that the drones of one host do not all plan at the same instant and
/// contend for its cores; each still plans from samples at most one state period old.
int StaggeredReplanPhase(int id, int replan_every_ticks);

/// The checks a receiver applies to samples in this mission (self_id -1 for the referee):
/// speeds up to 3 v_max and accelerations up to 10 a_max are plausible (a drone tracking at
/// v_max overshoots a little; a rogue or corrupt sample is far beyond).
ValidationLimits ValidationLimitsFor(const MissionConfig& mission, int self_id);
inline constexpr double kPlausibleSpeedFactor = 3.0;
inline constexpr double kPlausibleAccelFactor = 10.0;

}  // namespace sprr::agents
